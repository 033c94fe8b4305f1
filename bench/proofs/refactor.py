"""Prove that the register file generated from the register map (``hdl/rtl/registers.py``)
and the pieces split out of ``DecoderState`` (``engine_request.py``, ``table_port.py``,
``active_list.py``) are the circuit of revision REV (default 8e8e67f, the hand-written
``DecoderState``): yosys proves each design's Verilog equivalent to REV's
(:func:`hdl.flow.verilog.prove_equivalent`).

REV's tree is extracted (``git archive``) and its Verilog written by its own code in a
subprocess; the working tree's is written here. Registers pair by flattened name; every
flip-flop and memory of a moved piece is renamed to the name it had in REV's
``DecoderState`` by the table below, and one the table does not know is an error, so the
pairing depends on no alias wire.

    python bench/proofs/refactor.py [--against REV] [--small]
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hdl.contract.params import DecoderParams  # noqa: E402
from hdl.flow.verilog import coprocessor_verilog, decoder_verilog, prove_equivalent  # noqa: E402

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
_DECLARED = r"(?m)^\s+(?:wire|reg|input|output)\s+(?:signed\s+)?(?:\[[^\]]*\]\s+)?\\?([\w$.\[\]]+?) ?[;=\[]"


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


def old_verilog(rev, expr, workdir):
    """The Verilog that revision ``rev``'s own code writes for ``expr``."""
    tree = Path(workdir) / "tree"
    if not tree.exists():
        tree.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    code = f"{IMPORTS}; import sys; sys.stdout.write({expr})"
    return subprocess.run([sys.executable, "-c", code], cwd=tree, check=True,
                          capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(tree)}).stdout


def prove(name, rev, workdir, gate=None):
    """Prove design ``name`` of the working tree (or the Verilog ``gate``) equivalent
    to revision ``rev``'s; returns the last line of yosys's verdict."""
    expr, top = DESIGNS[name]
    gold = old_verilog(rev, expr, workdir)
    if gate is None:
        gate = eval(expr, {"DecoderParams": DecoderParams, "decoder_verilog": decoder_verilog,
                           "coprocessor_verilog": coprocessor_verilog,
                           "agent_shapes": _agent_shapes})
    cwd = Path(workdir) / re.sub(r"\W+", "_", name)
    status = prove_equivalent(gold, gate, top=top, cwd=cwd, renames=renames(gold, gate, top),
                              structural=False)
    return status.strip().splitlines()[-1].strip()


def _agent_shapes():
    from sim.loop import agent_shapes
    return agent_shapes()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default="8e8e67f", metavar="REV")
    ap.add_argument("--small", action="store_true", help="the small designs only")
    args = ap.parse_args(argv)
    failed = 0
    with tempfile.TemporaryDirectory(prefix="mba-refactor-") as tmp:
        for name in (SMALL if args.small else DESIGNS):
            t = time.perf_counter()
            try:
                verdict = prove(name, args.against, tmp)
            except Exception as exc:  # report and go on with the next design
                verdict = f"FAILED: {str(exc).strip().splitlines()[-1]}"
                failed += 1
            print(f"{name}: {verdict} ({time.perf_counter() - t:.0f} s)", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
