"""Benchmark: robot-world control steps per second on one core, all eight URFs on.

Usage::

    .venv/bin/python bench/speed/world.py [--scenario two_rooms] [--steps 20000]

Prints three figures, each as wall-clock and as CPU-time rate (best of ``--repeat``
runs; the CPU-time figure is the one to trust on a machine shared with other jobs):

* ``world.step``: steps per second of :meth:`sim.world.World.step` alone, driven by a
  precomputed random steering sequence (runs restart when they end), with the
  backward model on - the figure the co-simulation cares about; goal >= 20,000;
* ``sensors``: the ray caster alone (8 URFs x 5 rays against the static edges);
* ``with reference policy``: world plus the hand-coded reference controller.
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from sim.reference import ReferencePolicy, run_reference  # noqa: E402
from sim.world import BUILTIN_SCENARIOS, World  # noqa: E402

GOAL = 20_000


def timed(run):
    """Run ``run()`` -> n; return (n / wall seconds, n / CPU seconds of this process)."""
    w0, c0 = time.perf_counter(), time.process_time()
    n = run()
    return n / (time.perf_counter() - w0), n / max(time.process_time() - c0, 1e-9)


def bench_steps(world, ys):
    def run():
        info = world.reset()
        step, reset = world.step, world.reset
        for y in ys:
            if info.done:
                info = reset()
            info = step(y)
        return len(ys)
    return timed(run)


def bench_sensors(world, n):
    rng = np.random.default_rng(0)
    w, h = world.scenario.size
    poses = np.column_stack([rng.uniform(100, w - 100, n), rng.uniform(100, h - 100, n),
                             rng.uniform(-np.pi, np.pi, n)]).tolist()
    cast = world.caster.cast

    def run():
        for x, y, psi in poses:
            cast(x, y, psi)
        return n
    return timed(run)


def bench_policy(world, n):
    policy = ReferencePolicy(world.scenario.task)

    def run():
        info = world.reset()
        for _ in range(n):
            if info.done:
                info = world.reset()
            info = world.step(policy(info))
        return n
    return timed(run)


def best(fn, repeat):
    runs = [fn() for _ in range(repeat)]
    return max(r[0] for r in runs), max(r[1] for r in runs)


def reference_table(seeds):
    print("| scenario | bump mode | reached | mean steps | mean bumps |")
    print("|---|---|---|---|---|")
    for name in BUILTIN_SCENARIOS:
        for mode in ("backward", "rewind"):
            ms = [run_reference(name, seed=s, bump_mode=mode).metrics() for s in range(seeds)]
            reached = sum(m.reached_goal for m in ms)
            steps = sum(m.steps for m in ms) / len(ms)
            bumps = sum(m.bumps for m in ms) / len(ms)
            print(f"| {name} | {mode} | {reached}/{seeds} | {steps:.0f} | {bumps:.2f} |")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="two_rooms")
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reference-table", type=int, default=0, metavar="SEEDS",
                    help="instead: run the reference policy on every built-in for SEEDS "
                         "seeds per bump mode (3 cm noise, +-15 cm / +-8 deg start jitter) "
                         "and print the table of docs/world.md")
    args = ap.parse_args(argv)
    if args.reference_table:
        return reference_table(args.reference_table)

    world = World.from_scenario(args.scenario, seed=args.seed, bump_mode="backward")
    rng = np.random.default_rng(args.seed)
    ys = rng.choice([-1.0, 0.0, 1.0], size=args.steps).tolist()
    bench_steps(world, ys[:2000])  # warm up

    step_rate = best(lambda: bench_steps(world, ys), args.repeat)
    counters = world.counters
    sensor_rate = best(lambda: bench_sensors(world, args.steps), args.repeat)
    policy_rate = best(lambda: bench_policy(world, args.steps), args.repeat)
    print(f"scenario {args.scenario}: {len(world.edges)} static edges, "
          f"{world.caster.n_sensors} URFs x {world.caster.n_rays} rays, "
          f"{world.params.substeps} pymunk substeps per step; best of {args.repeat} x "
          f"{args.steps:,}")
    print(f"{'':24s}{'wall clock':>14s}{'CPU time':>14s}")
    for label, (wall, cpu) in (("world.step (steps/s)", step_rate),
                               ("sensors only (casts/s)", sensor_rate),
                               ("+ reference policy", policy_rate)):
        print(f"{label:24s}{wall:14,.0f}{cpu:14,.0f}")
    print(f"random steering, backward model: {counters['bumps']} bumps and "
          f"{counters['backward_steps']} backward steps in the last world.step run")
    verdict = "meets" if step_rate[1] >= GOAL else "BELOW"
    print(f"world.step {verdict} the goal of {GOAL:,} steps/s (CPU time; the wall-clock "
          "rate is lower when other jobs share the cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
