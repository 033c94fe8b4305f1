"""The paper's five modules coded in Python, as ``firmware/modules.py`` had them before
the declaration file: the reference the file's five are checked against
(``tests/firmware/test_declaration.py``), value for value.
(Table I as it was coded: ``firmware/modules.py`` has the table.)
"""

from __future__ import annotations

from firmware.template import sign, step_reward


#: Vacancy pursuing: steering towards each front URF A..E (degrees).
VP_TABLE = (-40.0, -20.0, 0.0, 20.0, 40.0)
#: Obstacle avoiding: steering away from each front URF A..E (degrees); C is decided
#: by the vacancy rule.
OA_TABLE = (20.0, 40.0, None, -40.0, -20.0)
#: Expected steering of either when there is no obstacle in front.
NO_OBSTACLE = 0.0

# URF indices in the tie-break order: nearest straight ahead first, left first.
_TIE_ORDER = (2, 1, 3, 0, 4)


def longest_front(s):
    """Index (0..4 = A..E) of the longest front reading, ties to the one nearest ahead."""
    r = s.readings
    return max(_TIE_ORDER, key=lambda k: (r[k], -_TIE_ORDER.index(k)))


def shortest_front(s):
    """Index (0..4 = A..E) of the shortest front reading, ties to the one nearest ahead."""
    r = s.readings
    return min(_TIE_ORDER, key=lambda k: (r[k], _TIE_ORDER.index(k)))


def no_obstacle_in_front(s, senses):
    """Table I's "no obstacle in front": C > clear_c and B, D > clear_bd."""
    r = s.readings
    return r[2] > senses.clear_c and r[1] > senses.clear_bd and r[3] > senses.clear_bd


def vp_expected(s, senses):
    """Vacancy pursuing's expected steering angle A (Table I, Sec. IV-B)."""
    if no_obstacle_in_front(s, senses):
        return NO_OBSTACLE
    return VP_TABLE[longest_front(s)]


def oa_expected(s, senses):
    """Obstacle avoiding's expected steering angle (Table I and the vacancy rule, Sec. IV-C)."""
    if no_obstacle_in_front(s, senses):
        return NO_OBSTACLE
    k = shortest_front(s)
    if k == 2:
        r = s.readings
        left = r[1] + senses.vacancy_a * r[0] + senses.vacancy_b * r[7]   # B, A, H
        right = r[3] + senses.vacancy_a * r[4] + senses.vacancy_b * r[5]  # D, E, F
        return -40.0 if left > right else 40.0
    return OA_TABLE[k]


def gs_expected(s, senses):
    """Goal seeking's expected steering: the wheel at the goal, -alpha within +-40."""
    return max(-40.0, min(40.0, -s.alpha))


def _sd(s):
    return min(s.readings[:5])


def _ld(s):
    return max(s.readings[:5])


def cruise_expected(s, senses):
    """E[y_cb] of eq. (17): sign(rho1 - SD); +1 = obstacle avoiding."""
    return sign(senses.rho1 - _sd(s))


def sb_expected(s, senses):
    """E[Y] of eq. (20): +1 (goal seeking) unless SD < rho2 and GD > rho2 (cruise).

    When SD and GD are both below rho2 the paper leaves the choice to "the sign
    function"; goal seeking is chosen (docs/paper.md R32: better than cruise, the same as
    sign(SD - GD)).
    """
    if _sd(s) < senses.rho2 and s.goal_distance > senses.rho2:
        return -1.0
    return 1.0


# ----------------------------------------------------------------------- primitives
def _theta_reward(theta):
    """The primitives' reward (Sec. IV-A, read from the prose): on |theta|, 0 while
    below the tolerance, 0 when it shrank, -1 when it grew (or stayed: u(0))."""
    def reward(before, after, senses):
        now = abs(theta(after.sensation, senses))
        prev = abs(theta(before.sensation, senses))
        return step_reward(now, prev, senses.theta_tolerance, senses.u_zero)
    return reward


def _steer_oracle(expected):
    def oracle(s, senses):
        d = expected(s, senses) - s.phi
        return sign(d) if abs(d) >= 7.5 else 0.0
    return oracle


def gs_inputs(s, senses):
    """S of goal seeking: (alpha clipped to +-alpha_clip, phi), degrees."""
    c = senses.alpha_clip
    return (max(-c, min(c, s.alpha)), s.phi)


def gs_theta(s, senses):
    """theta of eq. (12): alpha + phi (unclipped alpha)."""
    return s.alpha + s.phi


def vp_inputs(s, senses):
    """S of vacancy pursuing: (A, phi), A its expected steering angle (Sec. IV-B)."""
    return (vp_expected(s, senses), s.phi)


def vp_theta(s, senses):
    """theta of eq. (15): |A - phi|."""
    return vp_expected(s, senses) - s.phi


def oa_inputs(s, senses):
    """S of obstacle avoiding: (A, phi), A its expected steering angle (Sec. IV-C)."""
    return (oa_expected(s, senses), s.phi)


def oa_theta(s, senses):
    return oa_expected(s, senses) - s.phi






# ----------------------------------------------------------------------- compositions
def _eps_reward(expected):
    """The compositions' reward (eqs. 17-18, 20): eps = |E[Y] - y|; 0 while eps is
    below the tolerance, else -u(eps(t) - eps(t-1))."""
    def reward(before, after, senses):
        now = abs(expected(after.sensation, senses) - after.y)
        prev = None if before is None else abs(expected(before.sensation, senses) - before.y)
        return step_reward(now, prev, senses.eps_tolerance, senses.u_zero)
    return reward


def _choice_oracle(expected):
    return lambda s, senses: expected(s, senses)


def cruise_inputs(s, senses):
    """S of cruise: (LD, SD), the longest and shortest of A..E, cm (Sec. V-A).

    Decoder ranges LD 0..660, SD 0..300 cm: SD above 300 is "open" whatever its value,
    and the narrower range puts rho1 = 100 cm a third of the way up with twice the
    resolution (docs/firmware.md, "Decoder sizing").
    """
    return (_ld(s), _sd(s))


def sb_inputs(s, senses):
    """S of safety ensurance: (GD, SD), cm (Sec. V-B); decoder ranges GD 0..660 (farther
    reads as 660), SD 0..300."""
    return (s.goal_distance, _sd(s))


#: name -> (inputs, reward, judges, ranges, oracle, expected), as the five were declared.
PAPER_FIVE = {
    "goal_seeking": (gs_inputs, _theta_reward(gs_theta), "outcome", ((-90, 90), (-40, 40)),
                     _steer_oracle(gs_expected), gs_expected),
    "obstacle_avoiding": (oa_inputs, _theta_reward(oa_theta), "outcome",
                          ((-40, 40), (-40, 40)), _steer_oracle(oa_expected), oa_expected),
    "vacancy_pursuing": (vp_inputs, _theta_reward(vp_theta), "outcome",
                         ((-40, 40), (-40, 40)), _steer_oracle(vp_expected), vp_expected),
    "cruise": (cruise_inputs, _eps_reward(cruise_expected), "choice", ((0, 660), (0, 300)),
               _choice_oracle(cruise_expected), cruise_expected),
    "safety_ensurance": (sb_inputs, _eps_reward(sb_expected), "choice", ((0, 660), (0, 300)),
                         _choice_oracle(sb_expected), sb_expected),
}
CHILDREN = {"cruise": ("obstacle_avoiding", "vacancy_pursuing"),
            "safety_ensurance": ("goal_seeking", "cruise")}
