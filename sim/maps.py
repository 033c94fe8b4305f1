"""Generated maps checked feasible: the scenario generator plus the reference policy.

:func:`generate_feasible` draws map ``seed`` of a family (:mod:`sim.world.generate`)
and keeps it only if the reference policy (:mod:`sim.reference`: the firmware's own
Table I, driven by hand) reaches the goal from the map's start, without noise or
jitter and without a bump loop; else it draws again (attempt 1, 2, ...). So every map
is one that a reactive controller of the paper's structure can drive, with this car
(240 cm turning circle) and these sensors. The oracle's rate on the protocol's
jittered, noisy starts is then a measurement, not 100% by construction; its rate on
the nominal start is.
"""

from __future__ import annotations

from hdl.contract.errors import MbaError
from .reference import drive
from .world.generate import FAMILIES, generate
from .world.sensors import SensorParams
from .world.world import World

__all__ = ["generate_feasible", "feasible", "MAX_ATTEMPTS", "FAMILIES"]

#: Draws per seed before giving up.
MAX_ATTEMPTS = 50


def feasible(scenario):
    """Whether the reference policy drives ``scenario`` to the goal from its nominal
    start, with ideal sensors, without a bump loop. Returns ``(ok, metrics)``."""
    m = drive(World(scenario, sensors=SensorParams()))
    return bool(m.reached_goal and m.bump_loops == 0), m


def generate_feasible(family, seed, *, max_attempts=MAX_ATTEMPTS):
    """Map ``seed`` of ``family`` that :func:`feasible` accepts: ``(scenario, attempt)``."""
    for attempt in range(max_attempts):
        sc = generate(family, seed, attempt)
        ok, _ = feasible(sc)
        if ok:
            return sc, attempt
    raise MbaError(f"scenario family {family}, seed {seed}: no feasible map in "
                   f"{max_attempts} draws")
