"""The paper's experiments, the baselines, learning curves and generalisation, under
the one evaluation protocol of :mod:`sim.evaluate` (``docs/results.md``).

    python bench/experiments.py paper          [--seeds 10] [--starts 10] [--jobs 2]
    python bench/experiments.py curves         [--seeds 10] [--docs]
    python bench/experiments.py generalisation [--seeds 10] [--maps 100] [--train-maps 20]
    python bench/experiments.py all ...

``paper``: the four experiments of Fig. 8, each policy of :data:`POLICIES` (the agent,
untrained, three fixed grids, the oracle), 10 training seeds x 10 starts, learning on
and off: ``runs.csv`` (one row per run) and ``table.md`` in ``--out``/paper.
``curves``: success and bumps of the frozen policy after 0..40 training episodes,
ARM against the matched fixed grid, mean and band (min-max) over the seeds; the PNG
goes to ``--out``/curves and, with ``--docs``, to ``docs/img/learning-curves.png``.
``generalisation``: per family, each seed's agent trained on a mix of ``--train-maps``
generated maps (seeds 0..), evaluated from one protocol start on each of ``--maps``
unseen maps (seeds 1000..); the untrained agent and the oracle beside it.

Cells (one policy, scenario, seed) run in ``--jobs`` processes; every figure depends
only on its seeds, not on the process or the order.
"""

import argparse
import functools
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from hdl.contract.fileio import atomic_write_bytes, atomic_write_text
from sim.evaluate import (Protocol, aggregate, evaluate_cell, evaluate_maps, learning_curve,
                          records_csv)

ROOT = Path(__file__).resolve().parents[1]
#: scenario -> training episodes (experiment letter of Fig. 8)
EXPERIMENTS = {"open_place": 10, "corridor": 20, "simple_workspace": 20, "two_rooms": 30}
LETTERS = {"open_place": "(a)", "corridor": "(b)", "simple_workspace": "(c)",
           "two_rooms": "(d)"}
#: Fixed grids: 8 x 8 = 64 regions per module is about as many as ARM ends up with
#: (68-106 per module, docs/results.md); 4 x 4 coarser, 12 x 12 finer.
POLICIES = ("arm", "untrained", "grid:4", "grid:8", "grid:12", "reference")
CURVE_POINTS = (0, 2, 5, 10, 20, 30, 40)
CURVE_POLICIES = ("arm", "grid:8")
CURVE_STARTS = 5
FAMILIES = ("rooms", "corridors", "clutter")
GEN_POLICIES = ("arm", "untrained", "reference")
GEN_EPISODES = 60


def row_md(name, a, extra=""):
    lo, hi = a["ci95"]
    steps = "-" if a["steps_reached"] is None else f"{a['steps_reached']:.0f}"
    return (f"| {name} | {a['reached']}/{a['runs']} | {100 * a['success']:.0f}% "
            f"({100 * lo:.0f}-{100 * hi:.0f}) | {a['bumps']:.2f} | {a['bump_loops']} "
            f"({100 * a['loop_free']:.0f}%) | {steps} | {a['path_length_cm']:.0f} | "
            f"{a['min_clearance_cm']:.0f} | {a['neurons']:.0f} |{extra}")


HEAD = ("| policy | reached | success (95% CI) | bumps/run | bump loops (runs without) | "
        "steps (reached) | path cm | clearance cm | neurons |")
RULE = "|---|---|---|---|---|---|---|---|---|"


def table(records, groups, label):
    """Markdown: one table per learning mode, one row per group key."""
    out = []
    for learn in (True, False):
        out += [f"\n**{label}, learning {'on' if learn else 'off'}**\n", HEAD, RULE]
        for key, name in groups:
            sel = [r for r in records if r["learning"] == learn and key(r)]
            if sel:
                out.append(row_md(name, aggregate(sel)))
    return "\n".join(out) + "\n"


def run_cells(jobs, fn, cells):
    if jobs <= 1:
        return [fn(*c) for c in cells]
    with ProcessPoolExecutor(jobs) as pool:
        return list(pool.map(fn, *zip(*cells)))


def paper(args, protocol):
    out = Path(args.out) / "paper"
    cells = [(pol, sc, seed, ep, protocol) for sc, ep in EXPERIMENTS.items()
             for pol in POLICIES for seed in range(args.seeds)]
    t0 = time.perf_counter()
    results = run_cells(args.jobs, evaluate_cell, cells)
    records = [r for recs, _ in results for r in recs]
    train_s = {}
    for (pol, sc, *_), (_, secs) in zip(cells, results):
        train_s.setdefault((pol, sc), []).append(secs)
    md = [f"Protocol: {protocol}; {args.seeds} training seeds; wall "
          f"{time.perf_counter() - t0:.0f} s with {args.jobs} jobs.\n"]
    for sc, ep in EXPERIMENTS.items():
        groups = [((lambda r, p=p, s=sc: r["policy"] == p and r["scenario"] == s), p)
                  for p in POLICIES]
        md.append(table(records, groups, f"{LETTERS[sc]} {sc}, trained {ep} episodes"))
        md.append("training s per seed: " + ", ".join(
            f"{p} {statistics.mean(train_s[(p, sc)]):.1f}" for p in POLICIES) + "\n")
    atomic_write_text(out / "runs.csv", records_csv(records))
    atomic_write_text(out / "table.md", "\n".join(md))
    print("\n".join(md))
    return records


def curves(args, protocol):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim.world.plot import figure_bytes

    out = Path(args.out) / "curves"
    cells = [(pol, sc, seed, CURVE_POINTS, protocol) for sc in EXPERIMENTS
             for pol in CURVE_POLICIES for seed in range(args.seeds)]
    results = run_cells(args.jobs, functools.partial(learning_curve, starts=CURVE_STARTS),
                        cells)
    data = {}
    for (pol, sc, seed, *_), pts in zip(cells, results):
        data.setdefault((sc, pol), []).append(pts)
    fig, axes = plt.subplots(2, 4, figsize=(16, 7), sharex=True)
    summary = {}
    for col, sc in enumerate(EXPERIMENTS):
        for pol, colour in zip(CURVE_POLICIES, ("tab:blue", "tab:orange")):
            runs = data[(sc, pol)]
            for row, key in enumerate(("success", "bumps")):
                ys = [[p[key] for p in run] for run in runs]
                mean = [statistics.mean(v) for v in zip(*ys)]
                lo = [min(v) for v in zip(*ys)]
                hi = [max(v) for v in zip(*ys)]
                ax = axes[row][col]
                ax.plot(CURVE_POINTS, mean, color=colour, label=pol, marker="o")
                ax.fill_between(CURVE_POINTS, lo, hi, color=colour, alpha=0.2)
                summary.setdefault(sc, {}).setdefault(pol, {})[key] = mean
        axes[0][col].set_title(f"{LETTERS[sc]} {sc}")
        axes[0][col].set_ylim(-0.05, 1.05)
        axes[1][col].set_xlabel("training episodes")
    axes[0][0].set_ylabel("success (frozen policy)")
    axes[1][0].set_ylabel("bumps per run")
    axes[0][0].legend()
    fig.suptitle(f"Learning curves: mean and min-max band over {args.seeds} seeds, "
                 f"{CURVE_STARTS} protocol starts per point, exploration and learning off")
    fig.tight_layout()
    png = figure_bytes(fig, "png")
    atomic_write_bytes(out / "learning-curves.png", png)
    atomic_write_text(out / "curves.json", json.dumps(
        {"points": CURVE_POINTS, "curves": summary}, indent=1) + "\n")
    if args.docs:
        atomic_write_bytes(ROOT / "docs" / "img" / "learning-curves.png", png)
    for sc, pols in summary.items():
        for pol, d in pols.items():
            print(f"{sc:17s} {pol:8s} success " + " ".join(f"{v:.2f}" for v in d["success"])
                  + " | bumps " + " ".join(f"{v:.1f}" for v in d["bumps"]))
    return summary



def generalisation(args, protocol):
    from firmware.config import AgentConfig
    from sim.maps import generate_feasible

    config = None
    if args.bump_penalty:
        config = AgentConfig().with_senses(bump_penalty=args.bump_penalty)

    out = Path(args.out) / "generalisation"
    records, md = [], []
    t0 = time.perf_counter()
    for fam in FAMILIES if args.only is None else [args.only]:
        train_maps = [generate_feasible(fam, s)[0] for s in range(args.train_maps)]
        test_maps = [generate_feasible(fam, 1000 + s)[0] for s in range(args.maps)]
        cells = [(pol, train_maps, test_maps, seed, GEN_EPISODES, protocol)
                 for pol in GEN_POLICIES for seed in range(args.seeds if pol != "reference"
                                                           else 1)]
        results = run_cells(args.jobs, functools.partial(evaluate_maps, config=config), cells)
        recs = [dict(r, family=fam) for rs, _ in results for r in rs]
        records += recs
        groups = [((lambda r, p=p: r["policy"] == p), p) for p in GEN_POLICIES]
        md.append(table(recs, groups, f"{fam}: {args.maps} unseen maps, trained "
                        f"{GEN_EPISODES} episodes on {args.train_maps} others"))
        print(md[-1], flush=True)
    md.insert(0, f"Protocol: {protocol}; {args.seeds} training seeds (the oracle: seed 0's "
                 f"starts); bump penalty {args.bump_penalty}; wall "
                 f"{time.perf_counter() - t0:.0f} s with {args.jobs} jobs.\n")
    atomic_write_text(out / "runs.csv", records_csv(records))
    atomic_write_text(out / "table.md", "\n".join(md))
    return records


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=("paper", "curves", "generalisation", "all"))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--starts", type=int, default=10)
    ap.add_argument("--maps", type=int, default=100)
    ap.add_argument("--train-maps", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--docs", action="store_true", help="write the curves PNG into docs/img")
    ap.add_argument("--bump-penalty", type=float, default=0.0,
                    help="generalisation: train and run with this bump penalty (docs/firmware.md)")
    ap.add_argument("--only", default=None, help="generalisation: one family")
    ap.add_argument("--out", default=str(ROOT / "runs" / "experiments"))
    args = ap.parse_args()
    protocol = Protocol(seeds=args.seeds, starts=args.starts)
    if args.part in ("paper", "all"):
        paper(args, protocol)
    if args.part in ("curves", "all"):
        curves(args, protocol)
    if args.part in ("generalisation", "all"):
        generalisation(args, protocol)
    return 0


if __name__ == "__main__":
    sys.exit(main())
