"""Every built-in scenario is solvable: the hand-coded reference policy reaches the goal.

The later closed loop needs 9/10 seeds to reach the goal in each experiment; the
geometry is only fair if a reactive controller of the paper's structure (primitives
steering by sign(expected - phi), mixers as eqs. 17 and 20) manages it too, under
sensor noise and a jittered start, with either bump handling.
"""

import pytest

from hdl.contract.errors import MbaError
from sim.reference import ReferencePolicy, run_reference
from sim.world import BUILTIN_SCENARIOS, World

SEEDS = range(10)


def run(name, seed, bump_mode):
    return run_reference(name, seed=seed, bump_mode=bump_mode, noise_sigma=3.0,
                         start_jitter=(15.0, 8.0)).metrics()


CASES = [(name, mode) for name in BUILTIN_SCENARIOS for mode in ("backward", "rewind")
         # (c)'s obstacle stands across the path: the oracle meets it too late (cruise's
         # rho1 = 100 cm) and bumps once; rewound 100 cycles, a policy that does not learn
         # drives the same way into the same bump (the paper's simulator rewound a
         # learning agent)
         if (name, mode) != ("simple_workspace", "rewind")]


@pytest.mark.parametrize("name, bump_mode", CASES)
def test_reference_policy_solves_each_builtin(name, bump_mode):
    results = [run(name, seed, bump_mode) for seed in SEEDS]
    reached = sum(m.reached_goal for m in results)
    assert reached >= 9, [m.summary() for m in results if not m.reached_goal]
    # and without a pile of bumps: the geometry does not force bump loops
    assert sum(m.bumps for m in results) <= 2 * len(results)
    if bump_mode == "backward":
        assert sum(m.bump_loops for m in results) == 0


def test_reference_policy_replays_its_bump_when_rewound():
    """Why (c) with rewind is left out above: the same bump again and again."""
    m = run("simple_workspace", 0, "rewind")
    assert m.bumps > 10 and m.bump_loops >= 1


def test_reference_policy_follows_the_task():
    info = World.from_scenario("open_place").observe()
    gs = ReferencePolicy("goal_seeking")
    # goal up-left (alpha > 0): the wheel should turn left (negative), so y = -1
    assert info.alpha > 0 and gs(info) == -1.0 and gs.last_choice == "gs"
    cruise = ReferencePolicy("cruise")
    cruise(info)
    assert cruise.last_choice in ("oa", "vp")
    with pytest.raises(MbaError):
        ReferencePolicy("dancing")
