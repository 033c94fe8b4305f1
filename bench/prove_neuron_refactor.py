"""Prove that the neuron unit split into its pipeline stages is the circuit it was: the
Verilog of revision REV (default 8e8e67f, the tree before the split) and of the
working tree are equivalent (:func:`hdl.flow.verilog.prove_equivalent`: yosys
``equiv_make`` / ``equiv_struct`` / ``equiv_simple`` / ``equiv_status -assert``), for the
default decoder, the closed loop's five-decoder coprocessor and two small shapes,
without the merge by structure (``structural=False``: the structure is what changed).

Registers pair by flattened name, so each register that moved into a stage's component
(or took a name that says what it holds) is renamed back to its old name first: the
rules of ``RENAMES``, applied to the registers and memories that the working tree's
Verilog declares.

    python bench/prove_neuron_refactor.py [--against REV] [--break]

``--break`` proves against a copy of the working tree with a deliberate break (``BREAK``:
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hdl.flow.verilog import prove_equivalent  # noqa: E402

#: name -> (generator in hdl.flow.verilog, its arguments as Python source, top module)
DESIGNS = {
    "decoder (default shape)": ("decoder_verilog", "DecoderParams()", "arm_decoder"),
    "coprocessor (the closed loop's five decoders)":
        ("coprocessor_verilog", "agent_shapes()", "mba_coprocessor"),
    "decoder N8 n1 L1": ("decoder_verilog", "DecoderParams(neurons=8, dims=1)", "arm_decoder"),
    "coprocessor N8 n1 L1 + N8 n2 L2":
        ("coprocessor_verilog",
         "[DecoderParams(neurons=8, dims=1), DecoderParams(neurons=8, lanes=2)]",
         "mba_coprocessor"),
}

#: A deliberate break, for --break: (file, old text, new text), the enable of the
#: words to track a cycle late.
BREAK = ("hdl/rtl/neuron_unit.py",
         'tracked = delay(m, scan_read, SCAN_LATENCY, "scan_en")',
         'tracked = delay(m, scan_read, SCAN_LATENCY + 1, "scan_en")')

_NU = r"(.*\bneuron_unit)"
#: (new flattened name, old one) as regular expressions, the first that matches wins.
RENAMES = [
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

_MODULE = re.compile(r"^module (\S+) ", re.M)
_DECL = re.compile(r"^  (?:reg|wire) (?:signed )?(?:\[\d+:\d+\] )?(\\\S+ |\w+)"
                   r"(?: ?(\[\d+:\d+\]))?(?: ?(=))?", re.M)


def declared(text, top):
    """{flattened name: is a register or memory} of every reg and wire that Amaranth's
    Verilog ``text`` declares (its modules are named by their path from ``top``)."""
    names = {}
    for chunk in re.split(r"(?m)^(?=module )", text):
        head = _MODULE.match(chunk)
        if not head:
            continue
        path = head.group(1).lstrip("\\")
        prefix = "" if path == top else path[len(top) + 1:] + "."
        for d in _DECL.finditer(chunk):
            name = d.group(1).strip().lstrip("\\")
            if not name.startswith("$"):        # the backend's own, never a register
                names[prefix + name] = bool(d.group(2) or d.group(3))
    return names


def renames(gate, top):
    """The renames of ``gate``'s registers and memories by ``RENAMES`` (a register's
    numbered suffix, ``d$11``, is Amaranth's: it matches without it). A net of ``gate``
    that has the old name already (a port's wire, which may be another net: the
    neuron unit's input ``prune`` beside the old register ``prune``) is renamed aside
    first, to a name with a ``$``, which the proof makes private."""
    names = declared(gate, top)
    moves = {}
    for name, is_state in names.items():
        if not is_state:
            continue
        base = re.sub(r"\$\d+$", "", name)
        for new, old in RENAMES:
            hit = re.fullmatch(new, base)
            if hit:
                moves[name] = hit.expand(old)
                break
    assert not set(moves.values()) & set(moves), "a rename onto a renamed register"
    aside = {old: f"{old}$gate" for old in moves.values() if old in names}
    return {**aside, **moves}


def verilog(tree, fn, args):
    """The Verilog of ``fn(args)`` of :mod:`hdl.flow.verilog` as the source tree ``tree``
    writes it, in a fresh interpreter that imports that tree."""
    code = ("import sys\n"
            "from hdl.contract.params import DecoderParams\n"
            "from hdl.flow.verilog import decoder_verilog, coprocessor_verilog\n"
            "from sim.loop import agent_shapes\n"
            f"sys.stdout.write({fn}({args}))\n")
    env = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, check=True,
                          capture_output=True, text=True).stdout


_TREES = {}      # revision -> its extracted tree (removed at exit)


def old_verilog(rev, fn, args):
    """:func:`verilog` of revision ``rev`` (extracted once, ``git archive REV | tar -x``)."""
    if rev not in _TREES:
        _TREES[rev] = tempfile.TemporaryDirectory(prefix=f"mba-{rev}-")
        archive = subprocess.run(["git", "archive", rev], cwd=ROOT, check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", _TREES[rev].name], input=archive, check=True)
    return verilog(Path(_TREES[rev].name), fn, args)


def broken_tree(tmp):
    """A copy of the working tree with ``BREAK`` applied."""
    tree = Path(tmp) / "broken"
    shutil.copytree(ROOT, tree, ignore=shutil.ignore_patterns(
        ".git", ".venv", "runs", "build", "sim_build", "__pycache__"))
    path, old, new = BREAK
    text = (tree / path).read_text()
    assert text.count(old) == 1, f"the break's text must occur once in {path}"
    (tree / path).write_text(text.replace(old, new))
    return tree


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default="8e8e67f", metavar="REV",
                    help="the revision to prove against (default %(default)s)")
    ap.add_argument("--design", action="append", choices=list(DESIGNS),
                    help="only this design (repeatable; default all)")
    ap.add_argument("--break", dest="broken", action="store_true",
                    help="prove a deliberately broken working tree (BREAK): must fail")
    args = ap.parse_args(argv)
    failed = 0
    with tempfile.TemporaryDirectory(prefix="mba-prove-neuron-") as tmp:
        tree = broken_tree(tmp) if args.broken else ROOT
        for k, name in enumerate(args.design or DESIGNS):
            fn, fargs, top = DESIGNS[name]
            t = time.perf_counter()
            gold = old_verilog(args.against, fn, fargs)
            gate = verilog(tree, fn, fargs)
            try:
                # structural=False: the two differ in structure (the stages' modules)
                status = prove_equivalent(gold, gate, top=top, cwd=Path(tmp) / str(k),
                                          renames=renames(gate, top), structural=False)
                verdict = status.strip().splitlines()[-1].strip()
            except Exception as exc:  # report and go on with the next design
                verdict = f"FAILED: {str(exc).strip().splitlines()[-1]}"
                failed += 1
            print(f"{name}: {verdict} ({time.perf_counter() - t:.0f} s)", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
