"""The paper's four experiments (Sec. VI, Fig. 8), 10 seeds each, on any backend.

For each scenario and seed: train a fresh agent for a few episodes (``mba train``'s
function, the world seeded by the seed), then one evaluation run with learning on, as
the paper's robot kept learning, in a world with another seed. Prints a table and
writes each run's outputs into ``runs/experiments/<scenario>/seed<k>/``.

    python bench/experiments.py [--seeds 10] [--backend model|icarus|verilator]

Training always runs on the golden model (the paper trained in simulation); the
evaluation run is on ``--backend``, the RTL for icarus and verilator (one build,
reused by every run: ``--build-dir``).
"""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from sim.run import run
from sim.train import train

ROOT = Path(__file__).resolve().parents[1]
#: scenario -> training episodes
EXPERIMENTS = {"open_place": 10, "corridor": 10, "simple_workspace": 20, "two_rooms": 30}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--backend", default="model")
    ap.add_argument("--out", default=str(ROOT / "runs" / "experiments"))
    ap.add_argument("--only", default=None, help="one scenario")
    ap.add_argument("--build-dir", default=None,
                    help="icarus/verilator: build the Verilog here (default: under --out)")
    args = ap.parse_args()
    table = {}
    for name, episodes in EXPERIMENTS.items():
        if args.only and name != args.only:
            continue
        rows = []
        for seed in range(args.seeds):
            out = Path(args.out) / name / f"seed{seed}"
            out.mkdir(parents=True, exist_ok=True)
            ckpt = out / "agent.npz"
            t = time.perf_counter()
            train(name, episodes, seed=seed, out=ckpt, progress=False)
            t_train = time.perf_counter() - t
            s = run(name, args.backend, seed=1000 + seed, checkpoint=ckpt, out_dir=out,
                    progress=False, build_dir=args.build_dir or Path(args.out) / "build")
            s["train_s"] = round(t_train, 2)
            s["train_episodes"] = episodes
            rows.append(s)
            print(f"{name:17s} seed {seed}: reached={s['reached_goal']} steps={s['steps']} "
                  f"bumps={s['bumps']} path={s['path_length_cm']:.0f} cm "
                  f"train {t_train:.1f} s", flush=True)
        table[name] = rows
    print()
    print(f"{'experiment':17s} {'reached':>8s} {'steps':>12s} {'bumps':>10s} {'path cm':>13s} "
          f"{'train s':>8s}  neurons per module (mean)")
    summary = {}
    for name, rows in table.items():
        ok = sum(r["reached_goal"] for r in rows)
        steps = [r["steps"] for r in rows]
        bumps = [r["bumps"] for r in rows]
        path = [r["path_length_cm"] for r in rows]
        train_s = [r["train_s"] for r in rows]
        cats = {k: statistics.mean(r["categories"][k] for r in rows) for k in rows[0]["categories"]}
        summary[name] = {"reached": ok, "runs": len(rows), "steps_mean": statistics.mean(steps),
                         "bumps_mean": statistics.mean(bumps), "path_mean": statistics.mean(path),
                         "train_s_mean": statistics.mean(train_s), "categories_mean": cats}
        print(f"{name:17s} {ok:>3d}/{len(rows):<4d} {statistics.mean(steps):>7.0f} "
              f"({min(steps)}-{max(steps)}) {statistics.mean(bumps):>5.1f} ({max(bumps)}) "
              f"{statistics.mean(path):>8.0f} {statistics.mean(train_s):>8.1f}  "
              + " ".join(f"{k}={v:.0f}" for k, v in cats.items()))
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "experiments.json").write_text(json.dumps(
        {"backend": args.backend, "experiments": summary}, indent=1))
    return 0 if all(s["reached"] >= 0.9 * s["runs"] for s in summary.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
