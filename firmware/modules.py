"""The five modules of Fig. 1, loaded from their declaration ``firmware/agents/mba.toml``.

None has code of its own: each is a :class:`~firmware.template.Primitive` or
:class:`~firmware.template.Composition` built by :mod:`firmware.declaration` from the
file, in the vocabulary of :mod:`firmware.vocabulary`. The expected steering angles of
the lost Table I are the file's rule tables, resolved as ``docs/firmware.md`` explains
(equation by equation):

==================  =================================  ==========================
nearest/farthest     vacancy pursuing: towards the      obstacle avoiding: away
URF of A..E          longest reading                    from the shortest reading
==================  =================================  ==========================
A (left, +90 deg)    -40                                +20
B (front-left)       -20                                +40
C (ahead)            0                                  -40 if LeftVacancy >
                                                        RightVacancy else +40
D (front-right)      +20                                -40
E (right, -90 deg)   +40                                -20
no obstacle in       0                                  0
front
==================  =================================  ==========================

Steering angles in degrees, > 0 = right. "No obstacle in front": C > ``clear_c`` and
B, D > ``clear_bd`` (the robot's 300 / 250 cm). Ties between equal readings go to the
URF nearest straight ahead (C, then B, D, then A, E; left before right).
"""

from __future__ import annotations

from .declaration import paper_declaration

__all__ = ["GOAL_SEEKING", "OBSTACLE_AVOIDING", "VACANCY_PURSUING", "CRUISE",
           "SAFETY_ENSURANCE", "MBA", "PAPER", "vp_expected", "oa_expected", "gs_expected",
           "cruise_expected", "sb_expected"]

#: The paper's declaration (:class:`~firmware.declaration.Declaration`).
PAPER = paper_declaration()
#: The MBA of Fig. 1, in the order of its decoders on the coprocessor.
MBA = PAPER.modules
GOAL_SEEKING, OBSTACLE_AVOIDING, VACANCY_PURSUING, CRUISE, SAFETY_ENSURANCE = MBA

#: Expected values of the five, ``f(sensation, senses)``: the steering angles (Table
#: I; goal seeking's wheel at the goal) and E[Y] of eqs. (17) and (20).
gs_expected = GOAL_SEEKING.expected
oa_expected = OBSTACLE_AVOIDING.expected
vp_expected = VACANCY_PURSUING.expected
cruise_expected = CRUISE.expected
sb_expected = SAFETY_ENSURANCE.expected
