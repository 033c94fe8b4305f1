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


@pytest.mark.parametrize("bump_mode", ["backward", "rewind"])
@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_reference_policy_solves_each_builtin(name, bump_mode):
    results = [run(name, seed, bump_mode) for seed in SEEDS]
    reached = sum(m.reached_goal for m in results)
    assert reached >= 9, [m.summary() for m in results if not m.reached_goal]
    # and without a pile of bumps: the geometry does not force bump loops
    assert sum(m.bumps for m in results) <= 2 * len(results)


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
