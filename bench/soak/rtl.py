"""Soak of the generated Verilog against the golden model (not in CI).

    python bench/soak/rtl.py [--decodes 1000000] [--jobs 2] [--sim verilator]

Splits the decodes over several decoder shapes and simulators, runs them in parallel
jobs (one cocotb simulation each, ``cocotb_tests/tb_soak.py``), and prints decodes per
second and the mismatch count of each and in all.
"""

import argparse
import json
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from hdl.contract.params import DecoderParams
from sim.cosim import runner

ROOT = Path(__file__).resolve().parents[2]
# tb_soak imports tests.support: the simulator inherits this path through PYTHONPATH
sys.path.insert(0, str(ROOT))
SHAPES = [
    DecoderParams(neurons=16, dims=2, lanes=1),
    DecoderParams(neurons=32, dims=3, width=6, lanes=4, centre_frac=4),
    DecoderParams(neurons=64, dims=1, width=12, lanes=8, centre_frac=0),
    DecoderParams(neurons=32, dims=2, lanes=2),
    DecoderParams(neurons=128, dims=2, lanes=8),
    DecoderParams(neurons=24, dims=5, width=10, lanes=2, centre_frac=6),
]


def job(args):
    sim, params, decodes, seed, root = args
    out = Path(root) / f"soak-{sim}-{runner.shape_id(params)}-{seed}.json"
    built = runner.build(params, sim, build_root=Path(root) / f"b{seed}")
    try:
        runner.run(built, "tb_soak", test_dir=ROOT / "cocotb_tests",
                   extra_env={"MBA_SOAK_DECODES": str(decodes), "MBA_SOAK_SEED": str(seed),
                              "MBA_SOAK_OUT": str(out), "COCOTB_LOG_LEVEL": "WARNING"})
    except SystemExit:
        pass
    if not out.exists():
        return {"sim": sim, "params": params.to_dict(), "decodes": 0, "mismatches": 1,
                "first_mismatch": "the simulation did not finish", "decodes_per_s": 0}
    return {"sim": sim, **json.loads(out.read_text())}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--decodes", type=int, default=1_000_000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--sim", default="verilator,icarus",
                    help="comma-separated simulators; the first takes most of the work")
    args = ap.parse_args()
    sims = args.sim.split(",")
    # The faster simulator takes 90% of the decodes; each shape an equal share.
    plan = []
    for si, sim in enumerate(sims):
        share = (0.9 if si == 0 else 0.1 / (len(sims) - 1)) if len(sims) > 1 else 1.0
        per = int(args.decodes * share / len(SHAPES)) + 1
        for k, p in enumerate(SHAPES):
            plan.append((sim, p, per, 1000 * si + k + 1))
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mba-soak-") as root:
        with ProcessPoolExecutor(args.jobs) as pool:
            results = list(pool.map(job, [(*p, root) for p in plan]))
    wall = time.perf_counter() - t0
    total = sum(r["decodes"] for r in results)
    bad = sum(r["mismatches"] for r in results)
    print(f"{'sim':10s} {'shape':22s} {'decodes':>9s} {'per s':>7s} {'mismatches':>10s}  events")
    for r in results:
        p = DecoderParams(**r["params"])
        ev = r.get("events", {})
        print(f"{r['sim']:10s} {runner.shape_id(p):22s} {r['decodes']:>9,d} "
              f"{r['decodes_per_s']:>7.0f} {r['mismatches']:>10d}  "
              + " ".join(f"{k}={v}" for k, v in ev.items()))
        if r.get("first_mismatch"):
            print("   first mismatch:", r["first_mismatch"])
    print(f"total: {total:,d} decodes, {bad} mismatches, {wall:.0f} s wall, "
          f"{total / wall:,.0f} decodes/s over {args.jobs} jobs")
    return 1 if bad or total < args.decodes else 0


if __name__ == "__main__":
    sys.exit(main())
