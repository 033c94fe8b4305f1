"""Where the trained agent's bump loops happen on unseen generated maps, and which
module steered into them.

    python bench/analyses/loop_causes.py [--family rooms] [--maps 40] [--seed 0]

Trains the agent as ``sweeps/generalisation.toml`` does (60 episodes on a mix
of the family's maps 0-19, seed ``--seed``), runs it from one protocol start on each of
``--maps`` unseen maps (seeds 1000..) with learning on, and for every bump of a loop
(three bumps within 100 steps, :func:`sim.world.metrics.bump_loops`) reports whether a
wall's free end (a door jamb) lies within 150 cm, and which module had the wheel in the
step before it: goal seeking, or cruise with obstacle avoiding / vacancy pursuing.
"""

import argparse
import collections
import math
import sys

from firmware.checkpoint import restore
from sim.cosim.backends import make_agent
from sim.evaluate import Protocol, train_policy
from sim.loop import run_episode
from sim.maps import generate_feasible
from sim.world.metrics import LOOP_BUMPS, LOOP_STEPS


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default="rooms")
    ap.add_argument("--maps", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    p = Protocol(starts=1)
    train = [generate_feasible(args.family, s)[0] for s in range(20)]
    ck, _ = train_policy("arm", train, args.seed, 60, p)
    where, who = collections.Counter(), collections.Counter()
    runs = looped = 0
    for s in range(args.maps):
        m = generate_feasible(args.family, 1000 + s)[0]
        ends = [pt for w in m.walls for pt in (w.points[0], w.points[-1])]
        world = p.world(m)
        agent = make_agent("model", ck.config)
        restore(agent, ck)
        res = run_episode(agent, world, explore=False, rng=p.start_rng(args.seed, 0),
                          record=True)
        runs += 1
        if not res.metrics.bump_loops:
            continue
        looped += 1
        log = world.bump_log
        in_loop = set()
        for k in range(len(log) - LOOP_BUMPS + 1):
            if log[k + LOOP_BUMPS - 1][0] - log[k][0] <= LOOP_STEPS:
                in_loop.update(range(k, k + LOOP_BUMPS))
        for k in sorted(in_loop):
            step, x, y = log[k]
            near = min((math.dist((x, y), e) for e in ends), default=math.inf)
            where["a wall's free end within 150 cm" if near < 150 else "elsewhere"] += 1
            rec = res.trace[step - 1].modules
            sb, cr = rec.get("safety_ensurance"), rec.get("cruise")
            if sb is not None and sb.y > 0 or cr is None:
                who["goal seeking"] += 1
            else:
                who["cruise: obstacle avoiding" if cr.y > 0 else
                    "cruise: vacancy pursuing"] += 1
    total = sum(where.values())
    print(f"{args.family}: {looped} of {runs} runs with a bump loop; {total} bumps in loops")
    for name, c in (*where.most_common(), *who.most_common()):
        print(f"  {name}: {c} ({100 * c / max(1, total):.0f}%)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
