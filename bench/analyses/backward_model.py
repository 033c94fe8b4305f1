"""The backward model's exit test against bump loops: the reference policy on unseen
generated maps, for several settings of the world's backward model.

    python bench/analyses/backward_model.py [--maps 20] [--starts 3]

For each setting (World keyword arguments) and family (rooms, corridors, clutter): the oracle of
:mod:`sim.reference` from ``--starts`` protocol starts (:mod:`sim.evaluate`, seed 0) on
each of ``--maps`` generated maps (seeds 1000..): success, runs without a bump loop,
bumps per run. docs/world.md records the figures.
"""

import argparse
import sys

from sim.evaluate import Protocol, aggregate, run_record
from sim.maps import generate_feasible
from sim.reference import drive

SETTINGS = {
    "session 4 (min 5 steps, exit on B..D)": dict(min_backup_steps=5),
    "min 5 steps, exit on A..E": dict(min_backup_steps=5, backup_urfs="ABCDE"),
    "min 10 steps, exit on B..D (now)": dict(),
    "min 10 steps, exit on A..E": dict(backup_urfs="ABCDE"),
    "min 10 steps, exit at 150 cm": dict(backup_clear=150.0),
    "min 10 steps, reversing with the wheel at 20 degrees": dict(backup_steer=20.0),
    "min 10 steps, reversing with the wheel at 40 degrees": dict(backup_steer=40.0),
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=20)
    ap.add_argument("--starts", type=int, default=3)
    args = ap.parse_args()
    protocol = Protocol(starts=args.starts)
    maps = {f: [generate_feasible(f, 1000 + s)[0] for s in range(args.maps)]
            for f in ("rooms", "corridors", "clutter")}
    print("| backward model | rooms: reached, loop-free, bumps | corridors: the same | "
          "clutter: the same |")
    print("|---|---|---|---|")
    for name, kw in SETTINGS.items():
        cells = []
        for ms in maps.values():
            recs = []
            for m in ms:
                world = protocol.world(m, **kw)
                for j in range(args.starts):
                    mt = drive(world, rng=protocol.start_rng(0, j))
                    recs.append(run_record("reference", m.name, 0, j, True, mt))
            a = aggregate(recs)
            cells.append(f"{a['reached']}/{a['runs']}, {100 * a['loop_free']:.0f}%, "
                         f"{a['bumps']:.1f}")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
