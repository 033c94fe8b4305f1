"""The templates, critic and actor by hand: reward timing, resets, sign(0), u(0), the
mixers, the five modules' tables, and new modules added by declaration only."""

import numpy as np
import pytest

from hdl.contract.regmap import DecodeResult
from hdl.contract.errors import MbaError
from firmware import (CRUISE, GOAL_SEEKING, MBA, SAFETY_ENSURANCE, AgentConfig,
                          Composition, Primitive, Sensation)
from firmware.modules import oa_expected, sb_expected, vp_expected, cruise_expected
from firmware.template import PrimitiveTemplate, mix_pair, step_reward, unit_step
from sim.world import World, make_scenario
from sim.cosim.backends import make_agent
from sim.loop import run_episode


def sens(readings=(660,) * 8, alpha=0.0, gd=500.0, phi=0.0, **flags):
    return Sensation(tuple(float(r) for r in readings), float(alpha), float(gd), float(phi),
                     **flags)


class ScriptedDriver:
    """A stand-in for the decoder driver: returns the DecodeResults it is given."""

    def __init__(self, results):
        self.results = list(results)

    def decode(self, raw):
        return self.results.pop(0)


def result(active, created=None, pruned=None):
    return DecodeResult(tuple(active), created, pruned, False, 0, 0)


ALWAYS_PUNISH = Primitive("punished", lambda s, p: (s.phi,), lambda b, a, p: -1.0,
                          ranges=((-40, 40),))


def template(decl, results, **learning):
    cfg = AgentConfig().with_learning(neurons=8, **learning)
    mc = cfg.module(decl.name, decl.dims, decl.ranges)
    return PrimitiveTemplate(decl, mc, ScriptedDriver(results), np.random.default_rng(0),
                             cfg.senses)


def test_reward_is_credited_to_the_previous_action_through_its_traces():
    """Pitfall 1: r caused by y_t arrives at t+1 and goes through traces holding U_t, y_t."""
    t = template(ALWAYS_PUNISH, [result([0], created=0), result([1], created=1),
                                 result([1])], beta=0.1, actor_rate=10.0, delta=0.5,
                 discount=0.5)
    lam = t.critic.lam
    s1 = t.step(sens())
    assert s1.reward is None and s1.r_hat is None          # nothing to learn yet
    y1 = s1.y
    assert y1 in (-1.0, 1.0)
    s2 = t.step(sens(phi=30))
    # r_hat(2) = r + gamma_d p(2) - p(1) = -1 + 0 - 0
    assert s2.reward == -1.0 and s2.r_hat == -1.0
    assert t.critic.v[0] == pytest.approx(0.1 * -1.0 * (1 - lam))       # eq. (8)
    assert t.actor.w[0] == pytest.approx(10.0 * -1.0 * 0.5 * y1)        # eq. (11)
    assert t.critic.v[1] == 0.0 and t.actor.w[1] == 0.0                 # U(2) not yet credited
    y2 = s2.y
    s3 = t.step(sens(phi=30))
    p2 = 0.0                                      # v of neuron 1 before step 3 learned
    assert s3.r_hat == pytest.approx(-1.0 + 0.5 * s3.p - p2)
    # the trace of neuron 0 decayed once (lambda), neuron 1 got (1 - lambda)
    assert t.critic.v[1] == pytest.approx(0.1 * s3.r_hat * (1 - lam))
    assert t.actor.w[1] == pytest.approx(10.0 * s3.r_hat * 0.5 * y2)


def test_a_created_or_pruned_neuron_starts_from_nothing():
    t = template(ALWAYS_PUNISH, [result([0, 1]), result([0], pruned=1), result([1], created=1)])
    t.critic.v[:] = 5.0
    t.actor.w[:] = 5.0
    t.step(sens())
    t.step(sens())
    assert t.critic.v[1] == 0.0 and t.actor.w[1] == 0.0 and t.actor.trace[1] == 0.0
    t.critic.v[1] = t.actor.w[1] = 3.0
    t.step(sens())
    assert t.critic.v[1] == 0.0 and t.actor.w[1] == 0.0


def test_actor_weights_stay_within_the_limit_and_zero_means_none():
    """Eq. (11) moves w by alpha_a r_hat e_hat; the limit clips after it, 0 leaves it."""
    from firmware.actor import Actor
    held, free = Actor(3, 10.0, 0.5, limit=25.0), Actor(3, 10.0, 0.5, limit=0.0)
    for a in (held, free):
        a.update_trace([0, 2], 1.0)              # e_hat = (0.5, 0, 0.5)
        for _ in range(8):
            a.learn(1.0)                         # +5 a step on neurons 0 and 2
        a.learn(-0.4)                            # -2
    assert free.w.tolist() == [38.0, 0.0, 38.0]
    assert held.w.tolist() == [23.0, 0.0, 23.0]  # 25 reached at step 5, then -2
    assert AgentConfig().module("cruise", 2, ((0, 660), (0, 660))).learner.actor_limit == 1000


def test_sign_zero_is_broken_by_tie_noise_even_without_exploration():
    """Pitfall 4: w = 0 and no noise would give y = 0 forever."""
    t = template(ALWAYS_PUNISH, [result([0], created=0)] + [result([0])] * 50)
    ys = {t.step(sens(), explore=False).y for _ in range(51)}
    assert 0.0 not in ys


def test_unit_step_at_zero_and_the_reward_rule():
    assert unit_step(0.0, 1.0) == 1.0 and unit_step(0.0, 0.0) == 0.0
    assert unit_step(-1e-9) == 0.0 and unit_step(1e-9) == 1.0
    # a wrong choice that repeats (eps 2 -> 2) is punished with u(0) = 1 (pitfall 5)
    assert step_reward(2.0, 2.0, 0.2, u_zero=1.0) == -1.0
    assert step_reward(2.0, 2.0, 0.2, u_zero=0.0) == 0.0
    assert step_reward(0.0, 2.0, 0.2) == 0.0            # right: below the tolerance
    assert step_reward(10.0, 15.0, 2.0) == 0.0          # |theta| shrank
    assert step_reward(15.0, 10.0, 2.0) == -1.0         # |theta| grew
    assert step_reward(1.0, 10.0, 2.0) == 0.0


def test_mixer_of_eqs_16_and_19():
    assert mix_pair(1.0) == (1.0, 0.0)
    assert mix_pair(-1.0) == (0.0, 1.0)
    assert mix_pair(0.0) == (0.5, 0.5)


def test_table_one_as_resolved():
    senses = AgentConfig().senses
    open_front = sens((400, 660, 660, 660, 400, 660, 660, 660))
    assert vp_expected(open_front, senses) == 0.0 and oa_expected(open_front, senses) == 0.0
    # longest reading at E (right): steer right +40; shortest at B: away, +40
    r = sens((100, 80, 200, 300, 600, 660, 660, 660))
    assert vp_expected(r, senses) == 40.0
    assert oa_expected(r, senses) == 40.0
    r = sens((600, 300, 200, 80, 100, 660, 660, 660))
    assert vp_expected(r, senses) == -40.0 and oa_expected(r, senses) == -40.0
    # shortest at C: away to the side with more vacancy (B + 0.7 A + 0.5 H vs D + 0.7 E + 0.5 F)
    left_free = sens((500, 300, 90, 200, 100, 100, 660, 600))
    assert oa_expected(left_free, senses) == -40.0
    right_free = sens((100, 200, 90, 300, 500, 600, 660, 100))
    assert oa_expected(right_free, senses) == 40.0
    # eq. (17): obstacle avoiding when SD < rho1
    assert cruise_expected(sens((90, 660, 660, 660, 660, 0, 0, 0)), senses) == 1.0
    assert cruise_expected(sens((110, 660, 660, 660, 660, 0, 0, 0)), senses) == -1.0
    # eq. (20): cruise only when SD < rho2 and GD > rho2; both near: goal seeking
    near = (660, 660, 120, 660, 660, 0, 0, 0)
    assert sb_expected(sens(near, gd=400), senses) == -1.0
    assert sb_expected(sens(near, gd=100), senses) == 1.0
    assert sb_expected(sens(gd=400), senses) == 1.0


def test_fig1_is_assembled_from_declarations():
    assert [d.name for d in MBA] == ["goal_seeking", "obstacle_avoiding", "vacancy_pursuing",
                                     "cruise", "safety_ensurance"]
    assert CRUISE.children == ("obstacle_avoiding", "vacancy_pursuing")
    assert SAFETY_ENSURANCE.children == ("goal_seeking", "cruise")
    agent = make_agent("model")
    assert agent.default_root() == "safety_ensurance"
    assert type(agent.templates["goal_seeking"]) is type(agent.templates["vacancy_pursuing"])
    assert type(agent.templates["cruise"]) is type(agent.templates["safety_ensurance"])


def test_declarations_are_checked():
    bad_child = Composition("mix", CRUISE.inputs, CRUISE.reward, ranges=CRUISE.ranges,
                            children=("goal_seeking", "nowhere"))
    with pytest.raises(MbaError, match="nowhere"):
        make_agent("model", modules=(GOAL_SEEKING, bad_child))
    with pytest.raises(MbaError, match="twice"):
        make_agent("model", modules=(GOAL_SEEKING, GOAL_SEEKING))
    with pytest.raises(MbaError, match="judges"):
        make_agent("model", modules=(Primitive("p", GOAL_SEEKING.inputs, GOAL_SEEKING.reward,
                                               ranges=((0, 10),), judges="later"),))
    shared = Composition("other", CRUISE.inputs, CRUISE.reward, ranges=CRUISE.ranges,
                         children=("obstacle_avoiding", "goal_seeking"))
    with pytest.raises(MbaError, match="child of both"):
        make_agent("model", modules=MBA + (shared,))


# ----------------------------------------------------------------------- new modules
def lean_inputs(s, senses):
    return (s.phi,)


def lean_reward(before, after, senses):
    """Be steered hard left (phi <= -30): 0 there, else -1 unless phi moved left."""
    phi = after.sensation.phi
    if phi <= -30:
        return 0.0
    return 0.0 if phi < before.sensation.phi else -1.0


#: A new primitive, declared in a test: no template code.
LEAN_LEFT = Primitive("lean_left", lean_inputs, lean_reward, ranges=((-40, 40),),
                      doc="a test primitive: keep the wheel hard left")


OPEN = make_scenario(name="open", description="a big empty room", size=(3000, 3000),
                     start=(1500, 1500), heading=90, goal=(1500, 2900), goal_radius=40,
                     task="goal_seeking", max_steps=150)


def test_a_new_primitive_by_declaration_learns():
    agent = make_agent("model", AgentConfig().with_seed(1), modules=(LEAN_LEFT,))
    world = World(OPEN, seed=0)
    res = run_episode(agent, world, root="lean_left")
    phis = [r.phi for r in run_episode(agent, world, root="lean_left", record=True,
                                       explore=False).trace]
    assert np.mean(np.array(phis[20:]) <= -30) > 0.9, phis
    assert res.rewards["lean_left"]


def test_a_new_composition_over_a_new_primitive_by_declaration():
    """A composition of goal seeking and the new primitive, judged like eq. (17):
    it should choose lean_left (y = -1) while the goal is far, goal seeking near it."""

    def expected(s, senses):
        return 1.0 if s.goal_distance < 300 else -1.0

    def reward(before, after, senses):
        now = abs(expected(after.sensation, senses) - after.y)
        prev = None if before is None else abs(expected(before.sensation, senses) - before.y)
        return step_reward(now, prev, senses.eps_tolerance, senses.u_zero)

    chooser = Composition("chooser", lambda s, p: (s.goal_distance,), reward,
                          ranges=((0, 1000),), children=("goal_seeking", "lean_left"),
                          oracle=expected)
    modules = (GOAL_SEEKING, LEAN_LEFT, chooser)
    agent = make_agent("model", AgentConfig().with_seed(2), modules=modules)
    world = World("open_place", seed=0, max_steps=300)
    for _ in range(3):
        res = run_episode(agent, world, root="chooser")
    assert res.agreement["chooser"] > 0.9
    assert set(agent.templates) == {"goal_seeking", "lean_left", "chooser"}


def test_agent_flags_pause_and_restart_learning():
    agent = make_agent("model")
    s = sens(alpha=30.0)
    agent.step(s, root="goal_seeking")
    d = agent.step(sens(alpha=25.0, learning_paused=True), root="goal_seeking")
    assert d.y == 0.0 and d.steps["goal_seeking"].reward is not None   # the bump step learns
    assert not agent.templates["goal_seeking"].in_trial
    d = agent.step(sens(reversing=True, learning_paused=True), root="goal_seeking")
    assert d.y == 0.0 and not d.steps
    d = agent.step(sens(reversing=True), root="goal_seeking")          # last reversing step
    assert d.steps["goal_seeking"].reward is None and d.y != 0.0
    d = agent.step(sens(restart=True), root="goal_seeking")
    assert d.steps["goal_seeking"].reward is None


def test_unused_subtree_does_not_run_and_restarts_its_trial():
    agent = make_agent("model", AgentConfig().with_seed(0))
    far = sens(gd=600.0)                   # no obstacle: safety ensurance should learn GS
    ran = set()
    for _ in range(200):
        d = agent.step(far)
        ran |= set(d.steps)
        w = dict(zip(("goal_seeking", "cruise"), agent.templates["safety_ensurance"].mix(
            d.steps["safety_ensurance"].y)))
        for name, weight in w.items():
            assert (name in d.steps) == (weight > 0)
    assert {"goal_seeking", "cruise", "safety_ensurance"} <= ran
