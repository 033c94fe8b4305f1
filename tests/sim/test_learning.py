"""Learning tests of the firmware in the closed loop, each over five seeds (>= 4 must pass).

- Goal seeking alone learns to turn the wheel toward the goal: over a fixed drill of
  starts with the goal behind the car, repeated, the mean reward of the last 200 steps
  is clearly above that of the first 200 (the same starts, so only learning differs).
- Cruise learns to follow obstacle avoiding near obstacles and vacancy pursuing in the
  open: eps of eq. (17) falls, and in the end its choice agrees with sign(rho1 - SD)
  both near obstacles and in the open.
- Safety ensurance, trained from scratch for 20 episodes of Fig. 8(c), reaches the goal
  behind the obstacle (exploration off, learning on as on the paper's robot) with at most
  two bumps and in at most 300 steps (the hand-coded reference: ~130).

The numbers each seed gave are printed (``pytest -s``) and recorded in docs/firmware.md.
"""

import numpy as np
import pytest
from firmware.config import AgentConfig
from sim.world import World, load_scenario, make_scenario
from sim.cosim.backends import make_agent
from sim.loop import run_episode
from sim.world.sensors import SensorParams
from sim.train import train

SEEDS = range(5)


def at_least_4_of_5(outcomes):
    for seed, ok, text in outcomes:
        print(f"seed {seed}: {'pass' if ok else 'FAIL'}: {text}")
    passed = sum(ok for _, ok, _ in outcomes)
    assert passed >= 4, [text for _, ok, text in outcomes if not ok]
    return passed


# ----------------------------------------------------------------------- goal seeking
DRILL = make_scenario(name="gs_drill", description="goal seeking drill: the goal behind",
                      size=(3000, 3000), start=(1500, 1500), heading=90, goal=(1500, 2900),
                      goal_radius=40, task="goal_seeking", max_steps=12)


def goal_seeking_drill(seed, starts=17, repeats=6):
    """Goal seeking alone: ``starts`` short runs (12 steps) with the goal 45-180 degrees
    behind and a random initial wheel angle, the same list ``repeats`` times."""
    rng = np.random.default_rng(seed)
    worlds = []
    for _ in range(starts):
        a = rng.uniform(45, 180) * rng.choice([-1, 1])
        worlds.append(World(DRILL.with_changes(heading=90 - a,
                                               phi=float(rng.integers(-8, 9) * 5))))
    agent = make_agent("model", AgentConfig().with_seed(seed))
    rewards, agree = [], (0, 0)
    for rep in range(repeats):
        for w in worlds:
            res = run_episode(agent, w)
            rewards += res.rewards["goal_seeking"]
            if rep == repeats - 1:
                a, c = res.agree_counts["goal_seeking"]
                agree = (agree[0] + a, agree[1] + c)
    return np.mean(rewards[:200]), np.mean(rewards[-200:]), agree[0] / agree[1]


def test_goal_seeking_turns_the_wheel_toward_the_goal():
    out = []
    for seed in SEEDS:
        first, last, agree = goal_seeking_drill(seed)
        ok = last > first + 0.03 and agree >= 0.85
        out.append((seed, ok, f"mean reward first 200 steps {first:.3f}, last 200 {last:.3f}; "
                              f"wheel turned as the oracle asks in {agree:.0%} of the last pass"))
    at_least_4_of_5(out)


def test_goal_seeking_reaches_the_goal_in_the_open():
    out = []
    for seed in SEEDS:
        agent = make_agent("model", AgentConfig().with_seed(seed))
        world = World("open_place", seed=seed, start_jitter=(15.0, 60.0))
        reached = []
        for ep in range(6):
            res = run_episode(agent, world, rng=np.random.default_rng([seed, ep]))
            reached.append(res.metrics.reached_goal)
        ev = run_episode(agent, world, rng=np.random.default_rng([seed, 99]), explore=False)
        ok = ev.metrics.reached_goal and sum(reached) >= 5
        out.append((seed, ok, f"training episodes reached {sum(reached)}/6; after training "
                              f"{ev.metrics.summary()}"))
    at_least_4_of_5(out)


# ----------------------------------------------------------------------- cruise
def cruise_eps(agent, world, seed, rho1, *, learn, explore, k):
    """Run one corridor episode; eps of eq. (17) per cruise decision, and the share of
    decisions that chose as eps asks near obstacles (SD < rho1) and in the open."""
    res = run_episode(agent, world, rng=np.random.default_rng([seed, k]), learn=learn,
                      explore=explore, record=True)
    eps, near, open_ = [], [0, 0], [0, 0]
    for rec in res.trace:
        ms = rec.modules.get("cruise")
        if ms is None or ms.weight == 0:   # not run, or a learn-only bump step
            continue
        expected = rec.oracle["cruise"]
        eps.append(abs(expected - ms.y))
        bucket = near if min(rec.readings[:5]) < rho1 else open_
        bucket[0] += ms.y == expected
        bucket[1] += 1
    return np.mean(eps), near, open_


def test_cruise_learns_when_to_avoid_and_when_to_pursue():
    """eps of eq. (17) in the corridor: a fresh agent that does not learn chooses at random
    (eps about 1); one that learns brings eps down within its first episode and, in its
    fifth, chooses obstacle avoiding near obstacles and vacancy pursuing in the open."""
    out = []
    for seed in SEEDS:
        world = World("corridor", seed=seed, start_jitter=(15.0, 8.0), max_steps=800,
                      sensors=SensorParams(noise_sigma=3.0))
        agent = make_agent("model", AgentConfig().with_seed(seed))
        rho1 = agent.config.senses.rho1
        before, _, _ = cruise_eps(agent, world, seed, rho1, learn=False, explore=True, k=0)
        agent = make_agent("model", AgentConfig().with_seed(seed))
        runs = [cruise_eps(agent, world, seed, rho1, learn=True, explore=True, k=ep)
                for ep in range(5)]
        after, near, open_ = runs[-1]
        pn, po = near[0] / max(near[1], 1), open_[0] / max(open_[1], 1)
        ok = after < 0.3 and after < 0.5 * before and pn >= 0.8 and po >= 0.8 and \
            near[1] >= 20 and open_[1] >= 20
        out.append((seed, ok, f"eps (eq. 17) without learning {before:.2f}; learning, episodes "
                              f"1-5: {', '.join(f'{r[0]:.2f}' for r in runs)}; episode 5: "
                              f"obstacle avoiding near obstacles {pn:.0%} of {near[1]} steps, "
                              f"vacancy pursuing in the open {po:.0%} of {open_[1]}"))
    at_least_4_of_5(out)


# ----------------------------------------------------------------------- safety ensurance
def test_safety_ensurance_reaches_a_goal_behind_an_obstacle():
    out = []
    sc = load_scenario("simple_workspace")
    for seed in SEEDS:
        res = train(sc, 20, seed=seed, noise_sigma=3.0)
        agent = res.agent
        world = World(sc, seed=seed, start_jitter=(15.0, 8.0),
                      sensors=SensorParams(noise_sigma=3.0))
        ev = run_episode(agent, world, rng=np.random.default_rng([seed, 1000]), explore=False)
        m = ev.metrics
        ok = m.reached_goal and m.bumps <= 2 and m.steps <= 300
        out.append((seed, ok, f"training reached {sum(h['reached'] for h in res.history)}/20; "
                              f"after training: {m.summary()}"))
    at_least_4_of_5(out)


@pytest.mark.slow
def test_safety_ensurance_two_rooms_after_training():
    """Fig. 8(d): the two-room map after 30 training episodes (~25 s for five seeds)."""
    out = []
    for seed in SEEDS:
        res = train("two_rooms", 30, seed=seed, noise_sigma=3.0)
        world = World("two_rooms", seed=seed, start_jitter=(15.0, 8.0),
                      sensors=SensorParams(noise_sigma=3.0))
        ev = run_episode(res.agent, world, rng=np.random.default_rng([seed, 1000]),
                         explore=False)
        out.append((seed, ev.metrics.reached_goal, ev.metrics.summary()))
    at_least_4_of_5(out)
