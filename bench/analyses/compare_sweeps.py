"""Two sweeps of the same runs, compared run for run (paired by run id and record).

    python bench/analyses/compare_sweeps.py runs/sweeps/generalisation-five \
        runs/sweeps/generalisation-seven

Both directories hold a complete ``mba sweep`` of the same runs (the same scenarios,
seeds, starts, maps and protocol; e.g. one sweep file run with two ``--agent``s). For
each scenario and learning mode it prints, for A and for B, success, bumps per run and
the share of runs without a bump loop, and the paired difference B - A of each: its mean
over the training seeds (the unit that varies independently: each seed trains its own
agent) with a 95% bootstrap interval over seeds (10,000 resamples, seeded), and in how
many seeds B was better, equal, worse. Records are paired by (seed, start, map,
learning): the same world both times.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

METRICS = (("success", lambda r: r["reached"] == "True", 1),
           ("bumps/run", lambda r: int(r["bumps"]), -1),
           ("loop-free", lambda r: int(r["bump_loops"]) == 0, 1))


def records(out):
    """(scenario, policy, learning) -> seed -> [(key, record)] of every complete run in
    ``out``."""
    table = defaultdict(lambda: defaultdict(list))
    for run in sorted(Path(out).iterdir()):
        f = run / "records.csv"
        if not (run / "run.json").is_file() or not f.is_file():
            continue
        family = run.name.split(".")[0]
        with open(f, newline="") as fh:
            for r in csv.DictReader(fh):
                key = (r["scenario"], r["seed"], r["start"], r["learning"])
                table[(family, r["policy"], r["learning"] == "True")][int(r["seed"])] \
                    .append((key, r))
    return table


def bootstrap(diffs, n=10_000, seed=0):
    rng = np.random.default_rng(seed)
    d = np.asarray(diffs, dtype=float)
    means = d[rng.integers(0, len(d), (n, len(d)))].mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", help="sweep directory A (the baseline)")
    ap.add_argument("b", help="sweep directory B")
    args = ap.parse_args(argv)
    ta, tb = records(args.a), records(args.b)
    common = sorted(set(ta) & set(tb), key=lambda k: (k[0], k[1], not k[2]))
    if not common:
        sys.exit("compare_sweeps: the two directories share no runs")
    print(f"A = {args.a}\nB = {args.b}")
    for only, d in (("A", set(ta) - set(tb)), ("B", set(tb) - set(ta))):
        if d:
            left = ", ".join("/".join(map(str, k)) for k in sorted(d))
            print(f"(only in {only}, left out: {left})")
    print("\n| scenario | policy | learning | metric | A | B | B - A, mean over seeds (95% CI) "
          "| seeds B better / equal / worse |")
    print("|---|---|---|---|---|---|---|---|")
    for key in common:
        family, policy, learn = key
        sa, sb = ta[key], tb[key]
        if set(sa) != set(sb):
            sys.exit(f"compare_sweeps: {family} {policy}: the seeds differ")
        for name, value, better in METRICS:
            per_a, per_b, all_a, all_b = [], [], [], []
            for seed in sorted(sa):
                ra, rb = dict(sa[seed]), dict(sb[seed])
                if set(ra) != set(rb):
                    sys.exit(f"compare_sweeps: {family} seed {seed}: the records differ")
                va = [value(ra[k]) for k in sorted(ra)]
                vb = [value(rb[k]) for k in sorted(ra)]
                per_a.append(np.mean(va))
                per_b.append(np.mean(vb))
                all_a += va
                all_b += vb
            d = np.array(per_b) - np.array(per_a)
            lo, hi = bootstrap(d)
            sign = np.sign(d) * better
            if name == "bumps/run":
                show, diff = (lambda x: f"{x:.2f}"), (lambda x: f"{x:+.2f}")
            else:
                show, diff = (lambda x: f"{100 * x:.1f}%"), (lambda x: f"{100 * x:+.1f} pt")
            print(f"| {family} | {policy} | {'on' if learn else 'off'} | {name} "
                  f"| {show(np.mean(all_a))} | {show(np.mean(all_b))} | {diff(d.mean())} "
                  f"({diff(lo)} to {diff(hi)}) | {int((sign > 0).sum())} / "
                  f"{int((sign == 0).sum())} / {int((sign < 0).sum())} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
