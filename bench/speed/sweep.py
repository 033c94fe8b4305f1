"""The sweep engine's figures (docs/sweeps.md): scaling with workers, per-run overhead.

    python bench/speed/sweep.py scaling  [--sweep sweeps/paper.toml] [--workers 1 2]
    python bench/speed/sweep.py overhead [--runs 200] [--workers 1 2]

``scaling`` runs the whole sweep once per worker count, each into a fresh temporary
directory (nothing reused), and prints the wall time of each (LocalCluster start to
the last table written), the speed-up over the first and the efficiency (speed-up /
workers); with ``--check`` it also checks that every run's records are the same bytes
at every worker count.

``overhead`` is a sweep of empty runs: ``--runs`` runs of the oracle in open_place
whose run task returns at once with no records (no training, no episode), so what
remains is the engine: the Dask task (submit, schedule, send, return), writing the
run's two files, and the tables at the end. It prints the cluster's start-up, the
seconds per run, and for comparison a plain loop calling the same empty task.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

from sim.sweep import load_sweep, parse_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[2]


def empty_run(run, checkpoint, scenarios, protocol, learning, starts, build_root=None):
    """A run task that does nothing (the engine's overhead alone)."""
    return {"records": [], "neurons": {}, "seconds": 0.0}


def scaling(args):
    sweep = load_sweep(args.sweep)
    walls = {}
    with tempfile.TemporaryDirectory(prefix="mba-scaling-") as tmp:
        for w in args.workers:
            t0 = time.perf_counter()
            res = run_sweep(sweep, Path(tmp) / f"w{w}", workers=w, progress=False,
                            log=lambda m: None)
            walls[w] = time.perf_counter() - t0
            print(f"{sweep.name}: {len(res.done)} runs with {w} worker(s): {walls[w]:.0f} s",
                  flush=True)
        if args.check and len(args.workers) > 1:
            first = Path(tmp) / f"w{args.workers[0]}"
            for w in args.workers[1:]:
                same = all((first / r.id / "records.csv").read_bytes()
                           == (Path(tmp) / f"w{w}" / r.id / "records.csv").read_bytes()
                           for r in sweep.runs())
                print(f"records at {w} workers equal those at {args.workers[0]}: {same}")
    base = args.workers[0]
    print("| workers | wall s | speed-up | efficiency |\n|---|---|---|---|")
    for w in args.workers:
        s = walls[base] / walls[w]
        print(f"| {w} | {walls[w]:.0f} | {s:.2f} | {s / (w / base):.0%} |")


def overhead(args):
    text = (f"[sweep]\nseeds = {args.runs}\nstarts = 1\npolicies = [\"reference\"]\n"
            "[[scenario]]\nname = \"open_place\"\nepisodes = 0\n")
    sweep = parse_sweep(text, source="overhead.toml")
    t0 = time.perf_counter()
    for run in sweep.runs():
        empty_run({"id": run.id}, None, [], sweep.protocol, [True], 1)
    loop = time.perf_counter() - t0
    print(f"plain loop of {args.runs} empty tasks: {1e6 * loop / args.runs:.1f} us per run")
    for w in args.workers:
        with tempfile.TemporaryDirectory(prefix="mba-overhead-") as tmp:
            t0 = time.perf_counter()
            res = run_sweep(sweep, Path(tmp) / "out", workers=w, progress=False,
                            evaluate=empty_run, log=lambda m: None)
            wall = time.perf_counter() - t0
        run_s = res.seconds - res.cluster_s
        print(f"{w} worker(s): {len(res.done)} empty runs, {wall:.2f} s in all; cluster "
              f"start {res.cluster_s:.2f} s; then {run_s:.2f} s from the first submit to the "
              f"last table: {1e3 * run_s / args.runs:.1f} ms per run", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=("scaling", "overhead"))
    ap.add_argument("--sweep", default=str(ROOT / "sweeps" / "paper.toml"))
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--check", action="store_true",
                    help="scaling: compare every run's records across worker counts")
    args = ap.parse_args()
    (scaling if args.part == "scaling" else overhead)(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
