"""Prove that the refactored RTL is the circuit of revision REV (default 8e8e67f): the
register file generated from the register map (``hdl/rtl/registers.py``) with the
pieces split out of ``DecoderState`` (``engine_request.py``, ``table_port.py``,
``active_list.py``), and the neuron unit split into its pipeline stages (``scan.py``,
``update_walk.py``). yosys proves each design's Verilog equivalent to REV's
(:func:`hdl.flow.verilog.prove_equivalent`, ``structural=False``: the structure is what
changed, so only flip-flops, memories and ports pair).

REV's tree is extracted (``git archive``) and its Verilog written by its own code in a
subprocess; the working tree's is written here. Registers pair by flattened name; every
flip-flop and memory that moved is renamed to the name it had in REV by the tables
below (:data:`MOVED` for ``DecoderState``'s pieces, :data:`NEURON_RENAMES` for the
neuron unit's stages), and one the tables do not know is an error, so the pairing
depends on no alias wire.

    python bench/proofs/refactor.py [--against REV] [--small] [--break]

``--break`` proves a copy of the working tree with a deliberate break (:data:`BREAK`:
the trackers take each word a cycle late), which must fail.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hdl.contract.errors import MbaError
from hdl.flow.verilog import prove_equivalent

ROOT = Path(__file__).resolve().parents[2]

#: design -> (Python expression of its Verilog, top module); both trees evaluate it.
DESIGNS = {
    "decoder (default shape)": ("decoder_verilog(DecoderParams())", "arm_decoder"),
    "coprocessor (the closed loop's five decoders)":
        ("coprocessor_verilog(agent_shapes())", "mba_coprocessor"),
    "decoder N8 n1 L1": ("decoder_verilog(DecoderParams(neurons=8, dims=1))", "arm_decoder"),
    "coprocessor N8n1 + N8n2L2":
        ("coprocessor_verilog([DecoderParams(neurons=8, dims=1), "
         "DecoderParams(neurons=8, lanes=2)])", "mba_coprocessor"),
    "coprocessor 2 x N8n1 (shared engine)":
        ("coprocessor_verilog([DecoderParams(neurons=8, dims=1)] * 2)", "mba_coprocessor"),
}
SMALL = ("decoder N8 n1 L1", "coprocessor N8n1 + N8n2L2", "coprocessor 2 x N8n1 (shared engine)")
IMPORTS = ("from hdl.contract.params import DecoderParams; "
           "from hdl.flow.verilog import decoder_verilog, coprocessor_verilog; "
           "from sim.loop import agent_shapes")

#: The flip-flops and memories that have another name in the new design, by piece of
#: DecoderState ("": DecoderState itself), as the Verilog names them (a register that
#: drives a port is named after the port): their names in REV's DecoderState, fixed or
#: by pattern.
MOVED = {
    "": {r"(?:STATUS|RESULT|CYCLES)__(\w+)__r_data": str.lower,
         "DECODES__VALUE__r_data": "decodes"},
    "registers": {"stage": "stage", "bus__rdata": "rdata", "bus__err": "err",
                  "CTRL__AUTOSTART__data": "autostart", "CTRL__IRQ_EN__data": "irq_en",
                  r"(T_INI|T_MIN|PR_MIN|PRUNE_AT)__VALUE__data": str.lower,
                  r"RATES__(\w+_SHIFT)__data": str.lower,
                  "TABLE_INDEX__INDEX__data": "table_index",
                  r"INPUT(\d+)__LO__data": lambda k: f"raw{2 * int(k)}",
                  r"INPUT(\d+)__HI__data": lambda k: f"raw{2 * int(k) + 1}",
                  r"NORM_OFFSET(\d+)__VALUE__data": lambda i: f"offset{i}",
                  r"NORM_SCALE(\d+)__VALUE__data": lambda i: f"scale{i}"},
    "request": {"bus_start": "bus_start", "bus_clear": "bus_clear",
                "pend_start": "pend_start", "pend_clear": "pend_clear", "mine": "mine"},
    "table": {"shadow": "shadow", "commit": "commit", "commit_idx": "commit_idx",
              "high": "rows"},
    "active": {"even": "active0", "odd": "active1"},
}


_NU = r"(.*\bneuron_unit)"
#: (new flattened name, old one) as regular expressions, the first that matches wins.
NEURON_RENAMES = [
    # each lane's match test, a component of its own: it was distance{l}, the word's
    # delay scan_word{l}_d*, and the stage's registers s2_*{l}
    (_NU + r"\.match(\d+)\.manhattan\.(.+)", r"\1.distance\2.\3"),
    (_NU + r"\.match(\d+)\.word_d(\d+)", r"\1.scan_word\2_d\3"),
    (_NU + r"\.match(\d+)\.valid", r"\1.s2_vld\2"),
    (_NU + r"\.match(\d+)\.active", r"\1.s2_act\2"),
    (_NU + r"\.match(\d+)\.distance", r"\1.s2_d\2"),
    (_NU + r"\.match(\d+)\.pr", r"\1.s2_pr\2"),
    # registers that are a stage's output port
    (_NU + r"\.lists\.count__(\d+)", r"\1.cnt\2"),
    (_NU + r"\.update_read\.word", r"\1.old"),
    (_NU + r"\.write_back\.word", r"\1.wr_word"),
    (_NU + r"\.write_back\.valid", r"\1.upd_valid_d5"),
    (_NU + r"\.write_back\.lane", r"\1.upd_lane_d5"),
    (_NU + r"\.write_back\.addr", r"\1.upd_addr_d7"),
    (_NU + r"\.decision\.prune_victim", r"\1.prune"),
    # every other register and memory of a stage keeps its name
    (_NU + r"\.(?:trackers|lists|walk|update_read|write_back|decision)\.(\w+)", r"\1.\2"),
]

#: A deliberate break, for --break: (file, old text, new text), the enable of the
#: words to track a cycle late.
BREAK = ("hdl/rtl/neuron_unit.py",
         'tracked = delay(m, scan_read, SCAN_LATENCY, "scan_en")',
         'tracked = delay(m, scan_read, SCAN_LATENCY + 1, "scan_en")')

def old_name(piece, name):
    """The name in REV's DecoderState of flip-flop or memory ``name`` of ``piece``."""
    for pattern, old in MOVED[piece].items():
        match = re.fullmatch(pattern, name)
        if match:
            return old(*match.groups()) if callable(old) else old
    raise SystemExit(f"refactor: {piece or 'DecoderState'}.{name} has no counterpart "
                     "in the table")


def _modules(text, top):
    """Module path below ``top`` ("" for ``top``) -> its text (Amaranth names modules
    by their hierarchical path)."""
    out = {}
    for chunk in re.split(r"(?m)^(?=module )", text):
        head = re.match(r"module \\?(\S+?)[ (]", chunk)
        if head and (head.group(1) + ".").startswith(top + "."):
            out[head.group(1)[len(top) + 1:]] = chunk
    return out


def _names(text, top, pattern):
    """Flattened names that ``pattern`` finds in each module of ``text``."""
    return {f"{path}.{n}" if path else n: path
            for path, chunk in _modules(text, top).items()
            for n in re.findall(pattern, chunk) if not n.startswith("$")}


#: A clocked process's assignment (a flip-flop, or a memory's write), and a declaration.
_ASSIGNED = r"(?m)^\s+(?:if \(.*\) )?\\?([\w$.]+) ?(?:\[.*\] )?<="
_DECLARED = (r"(?m)^\s+(?:wire|reg|input|output)\s+(?:signed\s+)?(?:\[[^\]]*\]\s+)?"
             r"\\?([\w$.\[\]]+?) ?[;=\[]")


def renames(gold, gate, top):
    """Flattened gate name -> gold name for each flip-flop and memory of the gate that
    the gold does not have by that name (by :data:`MOVED`); a gate wire that has the
    gold name already (an alias) is renamed out of the way first. Checks that every
    flip-flop and memory of the gold then has its namesake in the gate."""
    gold_regs = set(_names(gold, top, _ASSIGNED))
    gate_names = set(_names(gate, top, _DECLARED))
    out = {}
    for reg, path in _names(gate, top, _ASSIGNED).items():
        if reg in gold_regs:
            continue
        name = _neuron_rename(reg)
        if name is not None:
            if name in gate_names:
                out[name] = name + "$alias"
            out[reg] = name
            continue
        state, piece = (path.rpartition(".")[0::2] if path.rpartition(".")[2] in MOVED
                        else (path, ""))
        name = f"{state}.{old_name(piece, reg.rpartition('.')[2])}"
        if name in gate_names:
            out[name] = name + "$alias"
        out[reg] = name
    unpaired = gold_regs - set(_names(gate, top, _ASSIGNED)) - set(out.values())
    if unpaired:
        raise SystemExit(f"refactor: no gate register for {', '.join(sorted(unpaired))}")
    return out


def _neuron_rename(reg):
    """REV's name of a neuron-unit stage's flip-flop or memory ``reg`` (Amaranth's
    numbered suffix, ``d$11``, matches without it), or None."""
    base = re.sub(r"\$\d+$", "", reg)
    for new, old in NEURON_RENAMES:
        hit = re.fullmatch(new, base)
        if hit:
            return hit.expand(old)
    return None


def old_verilog(rev, expr, workdir):
    """The Verilog that revision ``rev``'s own code writes for ``expr``."""
    tree = Path(workdir) / "tree"
    if not tree.exists():
        tree.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree_verilog(tree, expr)


def tree_verilog(tree, expr):
    """The Verilog that the source tree ``tree``'s own code writes for ``expr``."""
    code = f"{IMPORTS}; import sys; sys.stdout.write({expr})"
    return subprocess.run([sys.executable, "-c", code], cwd=tree, check=True,
                          capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(tree)}).stdout


def broken_tree(tmp):
    """A copy of the working tree with :data:`BREAK` applied."""
    tree = Path(tmp) / "broken"
    shutil.copytree(ROOT, tree, ignore=shutil.ignore_patterns(
        ".git", ".venv", "runs", "build", "sim_build", "site", "__pycache__"))
    path, old, new = BREAK
    text = (tree / path).read_text()
    assert text.count(old) == 1, f"the break's text must occur once in {path}"
    (tree / path).write_text(text.replace(old, new))
    return tree


def prove(name, rev, workdir, gate=None, tree=ROOT):
    """Prove design ``name`` of the source tree ``tree`` (or the Verilog ``gate``)
    equivalent to revision ``rev``'s; returns the last line of yosys's verdict."""
    expr, top = DESIGNS[name]
    gold = old_verilog(rev, expr, workdir)
    if gate is None:
        gate = tree_verilog(tree, expr)
    cwd = Path(workdir) / re.sub(r"\W+", "_", name)
    status = prove_equivalent(gold, gate, top=top, cwd=cwd, renames=renames(gold, gate, top),
                              structural=False)
    return status.strip().splitlines()[-1].strip()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default="8e8e67f", metavar="REV")
    ap.add_argument("--small", action="store_true", help="the small designs only")
    ap.add_argument("--break", dest="broken", action="store_true",
                    help="prove a deliberately broken working tree (BREAK): must fail")
    args = ap.parse_args(argv)
    failed = 0
    with tempfile.TemporaryDirectory(prefix="mba-refactor-") as tmp:
        tree = broken_tree(tmp) if args.broken else ROOT
        for name in (SMALL if args.small else DESIGNS):
            t = time.perf_counter()
            try:
                verdict = prove(name, args.against, tmp, tree=tree)
            except (MbaError, SystemExit) as exc:  # report and go on with the next design
                verdict = f"FAILED: {str(exc).strip().splitlines()[-1]}"
                failed += 1
            print(f"{name}: {verdict} ({time.perf_counter() - t:.0f} s)", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
