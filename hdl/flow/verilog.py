"""Verilog generation of the ARM decoder and of the coprocessor (and of any top, by
:func:`top_verilog`)."""

import collections
import re
from pathlib import Path

from amaranth.back import verilog

from ..contract.fileio import atomic_write_text
from ..rtl.bridge import BridgeTop
from ..rtl.coprocessor import Coprocessor
from ..rtl.decoder import ArmDecoder

__all__ = ["top_verilog", "decoder_verilog", "write_verilog", "coprocessor_verilog",
           "write_coprocessor_verilog", "merge_clocked_assignments",
           "procedural_part_assignments", "simulation_verilog", "REWRITES", "prove_equivalent",
           "bridge_verilog"]

#: The Verilog a simulator may run: ``exact``, the file ``mba verilog`` writes (what the
#: verification suites simulate); ``proven``, the same circuit rewritten so that an
#: event-driven simulator evaluates it cheaply, proven equivalent to ``exact`` by yosys
#: (``tests/hdl/test_equivalence.py``); ``gated``, ``proven`` with each merged clocked
#: process gated on a change flag, for Icarus only, correct by the simulator's event
#: ordering, which no tool here proves (``docs/verification.md`` has its gain).
REWRITES = ("exact", "proven", "gated")

# One flip-flop as Amaranth's Verilog backend writes it: a process of one non-blocking
# assignment.
_FF = re.compile(r"^  always @\(posedge (\w+)\)\n(    [^\n;]+ <= [^\n;]+;\n)", re.M)


def simulation_verilog(text, rewrite="proven"):
    """Amaranth's Verilog as a simulator runs it, by ``rewrite`` (:data:`REWRITES`):
    ``exact`` returns it unchanged; ``proven`` merges the clocked processes
    (:func:`merge_clocked_assignments`) and makes part-driven wires processes
    (:func:`procedural_part_assignments`); ``gated`` also gates the merged processes
    (``merge_clocked_assignments(..., gated=True)``, Icarus only)."""
    if rewrite not in REWRITES:
        raise ValueError(f"rewrite must be one of {', '.join(REWRITES)}, not {rewrite!r}")
    if rewrite == "exact":
        return text
    return procedural_part_assignments(
        merge_clocked_assignments(text, gated=rewrite == "gated"))


_PART = re.compile(r"^  assign (\\?\S+) ?\[(\d+)(?::(\d+))?\] = ([^\n;]+);\n", re.M)
_WIRE = re.compile(r"^  wire (?:\[(\d+):0\] )?(\\?\S+) ?;\n", re.M)


def procedural_part_assignments(text):
    """The same design with each wire that is driven part by part (``assign w[15:0] =
    a; assign w[31:16] = b;``, as Amaranth writes a struct's fields) made a reg driven
    by one ``always @*`` process of the same part assignments.

    Icarus joins a net's partial drivers in a strength-aware concatenation and converts
    it bit by bit for every reader whenever a part changes: with the coprocessor's
    66-bit neuron word going to every decoder, that conversion was two thirds of its
    time in the closed loop. A process of part assignments is the same function of the
    same inputs, held in a plain vector. Only wires whose parts cover every bit are
    changed.
    """
    out = []
    for chunk in re.split(r"(?m)^(?=module )", text):
        parts = collections.defaultdict(list)
        for m in _PART.finditer(chunk):
            parts[m.group(1)].append(m)
        widths = {m.group(2): int(m.group(1) or 0) + 1 for m in _WIRE.finditer(chunk)}
        whole = set()
        for name, ms in parts.items():
            bits = set()
            for m in ms:
                hi = int(m.group(2))
                bits |= set(range(int(m.group(3) or hi), hi + 1))
            if name in widths and bits == set(range(widths[name])):
                whole.add(name)
        if not whole:
            out.append(chunk)
            continue
        blocks = collections.defaultdict(list)

        def take(m, whole=whole, blocks=blocks):
            if m.group(1) not in whole:
                return m.group(0)
            blocks[m.group(1)].append("    " + m.group(0)[len("  assign "):])
            return ""
        chunk = _PART.sub(take, chunk)
        for name in whole:
            # An escaped identifier (\\new) ends at white space: keep one after it.
            sp = " " if name.startswith("\\") else ""
            chunk = re.sub(rf"(?m)^  wire ((?:\[\d+:0\] )?){re.escape(name)} ?;$",
                           lambda m, name=name, sp=sp: f"  reg {m.group(1)}{name}{sp};",
                           chunk, count=1)
        end = chunk.rindex("endmodule")
        chunk = (chunk[:end] + "".join("  always @* begin\n" + "".join(lines) + "  end\n"
                                       for lines in blocks.values()) + chunk[end:])
        out.append(chunk)
    return "".join(out)


def merge_clocked_assignments(text, *, gated=False):
    """The same design with each module's one-assignment clocked processes merged into
    one process per clock (at the end of the module).

    Amaranth writes every flip-flop as its own ``always @(posedge clk) q <= d;``.
    An event-driven simulator wakes each of those processes on every clock edge; Icarus
    spends most of an idle cycle there (measured: a five-decoder coprocessor clocks 1.7
    times faster merged). Non-blocking assignments to distinct registers in one process
    are the same circuit as in many, so nothing else changes; processes with more than
    one statement (memory ports) are left alone.

    ``gated``: the merged process does its assignments only when one of their right-hand
    sides has changed since its last edge (a flag that a process sensitive to them
    sets), since otherwise every register already holds its next value. Right-hand
    sides change after an edge (registers update in the NBA region) or from the
    testbench between edges, never in the active region of an edge, so the edge sees
    the flag of every change before it. Icarus then loads one flag per module and edge
    instead of every register's next value.
    """
    out = []
    for chunk in re.split(r"(?m)^(?=module )", text):
        ffs = {}

        def take(m, ffs=ffs):
            ffs.setdefault(m.group(1), []).append(m.group(2))
            return ""
        body = _FF.sub(take, chunk)
        if ffs:
            end = body.rindex("endmodule")
            merged = "".join(_merged_process(clk, regs, gated) for clk, regs in ffs.items())
            body = body[:end] + merged + body[end:]
        out.append(body)
    return "".join(out)


def _merged_process(clk, regs, gated):
    if not gated:
        return f"  always @(posedge {clk}) begin\n" + "".join(regs) + "  end\n"
    flag = f"\\mba$next_changed${clk} "      # an escaped name ends at white space
    rhs = [r.split(" <= ", 1)[1].rstrip().rstrip(";").rstrip() for r in regs]
    events = " or ".join(f"{r} " if r.startswith("\\") else r for r in rhs)
    return (f"  reg {flag}= 1'h1;\n"
            f"  always @({events}) {flag}= 1'h1;\n"
            f"  always @(posedge {clk})\n"
            f"    if ({flag}) begin\n"
            f"      {flag}= 1'h0;\n"
            + "".join("  " + r for r in regs) + "    end\n")



def top_verilog(top, *, name):
    """Plain Verilog-2005 of the component ``top`` with top module ``name``, as every
    Verilog of this project is written (no source locations, so that the text depends
    on the design alone). Callers above this module (the co-simulation of the board
    top, :class:`~.platform.BridgeTop`) pass their own components."""
    return verilog.convert(top, name=name, emit_src=False)


def decoder_verilog(params, learning=None, *, name="arm_decoder"):
    """Plain Verilog-2005 of one :class:`ArmDecoder` with top module ``name``.

    Ports: ``clk``, ``rst`` (active high), ``s_axil__*`` (AXI4-Lite), ``irq``, ``busy``.
    """
    return top_verilog(ArmDecoder(params, learning=learning), name=name)


def write_verilog(path, params, learning=None, *, name="arm_decoder"):
    atomic_write_text(path, decoder_verilog(params, learning, name=name))


def coprocessor_verilog(decoders=None, learning=None, *, name="mba_coprocessor"):
    """Plain Verilog-2005 of a :class:`~.coprocessor.Coprocessor` of ``decoders``
    (a sequence of DecoderParams; five default decoders when None).

    Ports: ``clk``, ``rst``, ``s_axil__*`` (AXI4-Lite, 16-bit address), ``irq``,
    ``irqs`` (one bit per decoder), ``busy``.
    """
    return top_verilog(Coprocessor(decoders=decoders, learning=learning), name=name)


def write_coprocessor_verilog(path, decoders=None, learning=None, *, name="mba_coprocessor"):
    atomic_write_text(path, coprocessor_verilog(decoders, learning, name=name))


def bridge_verilog(decoders, learning=None, *, divisor, name="mba_bridge"):
    """Plain Verilog-2005 of the board top without its pins
    (:class:`~hdl.rtl.bridge.BridgeTop`: the coprocessor of ``decoders`` behind the UART
    bridge, ``divisor`` clock cycles a bit). Ports: ``clk``, ``rst``, ``rx``, ``tx``,
    ``led``, ``busy``."""
    return top_verilog(BridgeTop(divisor=divisor, decoders=decoders, learning=learning),
                       name=name)


def prove_equivalent(gold, gate, *, top, cwd, renames=None, structural=True):
    """Prove with yosys that two Verilog texts of module ``top`` are the same circuit.

    Both are elaborated (``proc``, ``flatten``, memories kept whole), paired net by net
    by name (``equiv_make``), merged where their structure agrees
    (``equiv_struct -icells``), and the rest proven by SAT (``equiv_simple``); the check
    fails unless every pair is proven (``equiv_status -assert``). Registers pair by name,
    so this is a proof for changes that keep every register (the simulators' rewrites,
    a refactor that moves registers between modules), not for a change of state
    encoding.

    ``structural=False`` is for two sources of one circuit (a refactor): their
    combinational nets' names (Amaranth's numbered ``$N``, a name that now means another
    signal) need not agree, so only flip-flops and ports pair (every other net is made
    private), memories become flip-flops named by word (``memory_map``: yosys orders a
    memory's read ports by no rule that two netlists share), and nothing is merged by
    structure (which assumes the same netlist): each flip-flop's next state is proven by
    SAT from the paired ones.

    Parameters
    ----------
    gold, gate : str
        The two Verilog texts.
    top : str
        Their top module.
    cwd : str or os.PathLike
        A directory to work in.
    renames : dict of str to str, optional
        Flattened names of ``gate``'s nets and memories to give the names they have in
        ``gold`` before pairing (a register or a memory moved into another module has
        another hierarchical name). A name that is not there, or a new name that is
        taken, is an error.
    structural : bool
        ``gate`` is ``gold`` rewritten as text (the same netlist); see above.

    Returns
    -------
    str
        yosys's ``equiv_status`` lines.
    """
    from .tools import run_yosys
    cwd = Path(cwd)
    cwd.mkdir(parents=True, exist_ok=True)
    (cwd / "gold.v").write_text(gold)
    (cwd / "gate.v").write_text(gate)
    design = "".join(
        f"read_verilog {side}.v; hierarchy -top {top}; proc; flatten; rename {top} {side}; "
        f"design -stash {side}; " for side in ("gold", "gate"))
    (cwd / "renames.ys").write_text("cd gate\n" + "".join(
        _rename(a, b) for a, b in (renames or {}).items()) + "cd ..\n")
    script = (design + "design -copy-from gold -as gold gold; "
              "design -copy-from gate -as gate gate; "
              "memory -nomap; script renames.ys; "
              + ("" if structural else
                 "memory_map; rename -hide w:* t:$dff %x:+[Q] w:* %i %d; ")
              + "opt_clean; async2sync; "
              "equiv_make gold gate equiv; hierarchy -top equiv; opt_clean; "
              + ("equiv_struct -icells; " if structural else "") + "equiv_simple -short; "
              "tee -o equiv_status.txt equiv_status -assert")
    run_yosys(script, cwd)
    return (cwd / "equiv_status.txt").read_text()


def _rename(old, new):
    """yosys commands that rename net or memory ``old`` to ``new`` (after ``memory
    -nomap``: a memory is a ``$mem_v2`` cell, paired by its name and its MEMID)."""
    b = _yosys_id(new)
    return f"rename {_yosys_id(old)} {b}\nsetparam -set MEMID \"\\{new}\" {b} t:$mem_v2 %i\n"


def _yosys_id(name):
    """A net name as a yosys command names it: escaped unless a plain identifier."""
    return name if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_$]*", name) else "\\" + name
