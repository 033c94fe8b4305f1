"""The neuron table's collision property (``hdl.formal.CollisionProperties`` /
``CoprocessorCollisionProperties``: no bank port loads the word of an address written
in its read's cycle) proven by k-induction on a shape the flow builds; prints the
shape, the time and SymbiYosys's verdict.

    .venv/bin/python bench/proofs/collisions.py [--neurons 128] [--lanes 4] [--coprocessor]

Without --neurons/--lanes the default decoder (or, with --coprocessor, the default
five-decoder coprocessor, the board's). Figures: docs/verification.md ("No read that
collides with a write reaches a result").
"""

import argparse
import sys
import tempfile
import time

from hdl.contract.errors import MbaError
from hdl.contract.params import DecoderParams
from hdl.formal import CollisionProperties, CoprocessorCollisionProperties, check


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--neurons", type=int, help="N (default: the default decoder's)")
    ap.add_argument("--lanes", type=int, help="L (default: the default decoder's)")
    ap.add_argument("--coprocessor", action="store_true",
                    help="the coprocessor: five decoders of the shape (default: the "
                         "default coprocessor)")
    args = ap.parse_args(argv)
    shaped = args.neurons is not None or args.lanes is not None
    given = {k: v for k, v in (("neurons", args.neurons), ("lanes", args.lanes)) if v}
    p = DecoderParams(**given)
    if args.coprocessor:
        harness = CoprocessorCollisionProperties([p] * 5 if shaped else None)
    else:
        harness = CollisionProperties(p)
    what = (f"{type(harness).__name__} "
            + (f"N={p.neurons} L={p.lanes}" if shaped or not args.coprocessor else "default"))
    t = time.time()
    with tempfile.TemporaryDirectory(prefix="mba-collisions-") as wd:
        try:
            summary = check(harness, "prove", depth=2, workdir=wd, solver="boolector")
            verdict = "PASS"
        except MbaError as exc:
            summary, verdict = str(exc), "FAIL"
    print(f"{what}: k-induction depth 2: {verdict} in {time.time() - t:.0f} s")
    print(summary)
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
