"""Benchmark: robot-world control steps per second on one core, all eight URFs on.

Usage::

    .venv/bin/python bench/bench_world.py [--scenario two_rooms] [--steps 20000]

Prints three figures (best of ``--repeat`` runs):

* ``world.step``: steps per second of :meth:`mba.sim.World.step` alone, driven by a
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

from mba.sim import ReferencePolicy, World  # noqa: E402

GOAL = 20_000


def bench_steps(world, ys):
    info = world.reset()
    n = len(ys)
    t0 = time.perf_counter()
    for i in range(n):
        if info.done:
            info = world.reset()
        info = world.step(ys[i])
    return n / (time.perf_counter() - t0)


def bench_sensors(world, n):
    rng = np.random.default_rng(0)
    w, h = world.scenario.size
    poses = np.column_stack([rng.uniform(100, w - 100, n), rng.uniform(100, h - 100, n),
                             rng.uniform(-np.pi, np.pi, n)]).tolist()
    cast = world.caster.cast
    t0 = time.perf_counter()
    for x, y, psi in poses:
        cast(x, y, psi)
    return n / (time.perf_counter() - t0)


def bench_policy(world, n):
    policy = ReferencePolicy(world.scenario.task)
    info = world.reset()
    t0 = time.perf_counter()
    for _ in range(n):
        if info.done:
            info = world.reset()
        info = world.step(policy(info))
    return n / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="two_rooms")
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    world = World.from_scenario(args.scenario, seed=args.seed, bump_mode="backward")
    rng = np.random.default_rng(args.seed)
    ys = rng.choice([-1.0, 0.0, 1.0], size=args.steps).tolist()
    bench_steps(world, ys[:2000])  # warm up

    step_rate = max(bench_steps(world, ys) for _ in range(args.repeat))
    sensor_rate = max(bench_sensors(world, args.steps) for _ in range(args.repeat))
    policy_rate = max(bench_policy(world, args.steps) for _ in range(args.repeat))
    counters = world.counters
    print(f"scenario {args.scenario}: {len(world.edges)} static edges, "
          f"{world.caster.n_sensors} URFs x {world.caster.n_rays} rays, "
          f"{world.params.substeps} pymunk substeps per step")
    print(f"world.step:            {step_rate:10,.0f} steps/s  (goal >= {GOAL:,})")
    print(f"sensors only:          {sensor_rate:10,.0f} casts/s")
    print(f"with reference policy: {policy_rate:10,.0f} steps/s")
    print(f"(last run: {counters['bumps']} bumps, {counters['backward_steps']} backward steps)")
    return 0 if step_rate >= GOAL else 1


if __name__ == "__main__":
    sys.exit(main())
