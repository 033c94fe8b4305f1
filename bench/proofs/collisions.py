"""Deeper bounded checks of the table's collisions than ``make test`` affords
(``hdl.formal.CollisionProperties`` / ``CoprocessorCollisionProperties``, with
boolector): prints the depth, the time and SymbiYosys's verdict.

    .venv/bin/python bench/proofs/collisions.py --depth 16 [--lanes 1] [--neurons 2]
        [--coprocessor] [--cover]

Figures: docs/verification.md ("A read that collides with a write is never used").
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
    ap.add_argument("--depth", type=int, default=16)
    ap.add_argument("--neurons", type=int, default=2)
    ap.add_argument("--lanes", type=int, default=1)
    ap.add_argument("--coprocessor", action="store_true",
                    help="two decoders sharing an engine behind the AXI4-Lite slave")
    ap.add_argument("--cover", action="store_true", help="the covers (deep ones included)")
    args = ap.parse_args(argv)
    p = DecoderParams(neurons=args.neurons, dims=1, width=4, lanes=args.lanes, centre_frac=0)
    harness = (CoprocessorCollisionProperties(p) if args.coprocessor
               else CollisionProperties(p, deep_covers=args.cover))
    mode = "cover" if args.cover else "bmc"
    t = time.time()
    with tempfile.TemporaryDirectory(prefix="mba-collisions-") as wd:
        try:
            summary = check(harness, mode, depth=args.depth, workdir=wd, solver="boolector")
            verdict = "PASS"
        except MbaError as exc:
            summary, verdict = str(exc), "FAIL"
    print(f"{type(harness).__name__} N={args.neurons} L={args.lanes} {mode} depth "
          f"{args.depth}: {verdict} in {time.time() - t:.0f} s")
    print(summary)
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
