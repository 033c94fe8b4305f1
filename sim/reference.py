"""A hand-coded reference policy: the firmware's own Table I, driven by hand.

This is the oracle of the preliminary floating-point experiment (docs/paper.md,
section 11): every primitive steers by ``y = sign(expected - phi)``
towards the expected steering angle that its module's reward asks for, and the mixers
choose as eqs. (17) and (20) ask. The expected angles and the choices are the
firmware's (:mod:`firmware.modules`, from ``firmware/agents/mba.toml``: Table I with
its "no obstacle in front" row, ties to the URF nearest straight ahead, the vacancy
rule of Sec. IV-C), read here rather
than copied, so that there is one Table I. It shows that each scenario is solvable by
a reactive controller of the paper's structure, and it is the yardstick (the ceiling)
of the learned closed loop.

It sits above the loop (it reads the world's ``StepInfo`` as the firmware's
:class:`~firmware.template.Sensation`, :func:`sim.loop.sensation_from_info`), beside
the co-simulation: the world itself knows no firmware.
"""

from __future__ import annotations

from firmware.actor import sign
from firmware.config import Senses
from firmware.modules import (cruise_expected, gs_expected, oa_expected, sb_expected,
                              vp_expected)
from .loop import sensation_from_info
from hdl.contract.errors import MbaError
from .world.scenario import TASKS
from .world.sensors import SensorParams
from .world.world import World

__all__ = ["ReferencePolicy", "run_reference", "drive"]


class ReferencePolicy:
    """Reactive oracle for one task.

    Parameters
    ----------
    task : str
        One of the scenario tasks (:data:`sim.world.scenario.TASKS`).
    senses : firmware.config.Senses, optional
        The modules' constants (rho1 and rho2 of eqs. 17 and 20, "no obstacle in
        front", the vacancy weights); default the firmware's.

    Examples
    --------
    >>> from sim.reference import ReferencePolicy
    >>> from sim.world import World
    >>> world = World.from_scenario("two_rooms", seed=0)
    >>> policy = ReferencePolicy(world.scenario.task)
    >>> info = world.reset()
    >>> while not info.done:
    ...     info = world.step(policy(info))
    """

    def __init__(self, task="safety_ensurance", senses=None):
        if task not in TASKS:
            raise MbaError(f"task '{task}' is not allowed; allowed: {', '.join(TASKS)}")
        self.task = task
        self.senses = senses if senses is not None else Senses()
        #: Which primitive drove the last decision: "gs", "oa" or "vp".
        self.last_choice = None

    def _cruise(self, s):
        # eq. (17): +1 = obstacle avoiding, else vacancy pursuing
        if cruise_expected(s, self.senses) > 0:
            self.last_choice = "oa"
            return oa_expected(s, self.senses)
        self.last_choice = "vp"
        return vp_expected(s, self.senses)

    def expected(self, info):
        """Expected steering angle for the task (degrees, > 0 = right)."""
        s = sensation_from_info(info)
        if self.task == "cruise":
            return self._cruise(s)
        # eq. (20): -1 = cruise, else goal seeking
        if self.task == "safety_ensurance" and sb_expected(s, self.senses) < 0:
            return self._cruise(s)
        self.last_choice = "gs"
        return gs_expected(s, self.senses)

    def __call__(self, info):
        """Steering command ``y = sign(expected - phi)`` in {-1, 0, 1}."""
        return sign(self.expected(info) - info.phi)


def drive(world, rng=None):
    """Drive ``world`` with the reference policy of its task to the end of the run:
    from a reset with ``rng`` if given, else from where it is. Returns its metrics."""
    policy = ReferencePolicy(world.scenario.task)
    info = world.observe() if rng is None else world.reset(rng=rng)
    while not info.done:
        info = world.step(policy(info))
    return world.metrics()


def run_reference(scenario, seed=0, bump_mode=None, noise_sigma=3.0, start_jitter=(15.0, 8.0),
                  **world_kwargs):
    """Drive a scenario with the reference policy to the end of the run.

    Parameters
    ----------
    scenario : Scenario, str or os.PathLike
    seed : int
        World seed (start jitter and sensor noise).
    bump_mode : str, optional
        Default: the scenario's.
    noise_sigma : float
        Range-finder noise (cm).
    start_jitter : (float, float)
        Start perturbation (cm, degrees), see :class:`sim.world.world.World`.
    **world_kwargs
        Passed to :class:`sim.world.world.World`.

    Returns
    -------
    World
        The world at the end of the run (``world.metrics()``, ``world.trajectory``).
    """
    world = World(scenario, seed=seed, bump_mode=bump_mode, start_jitter=start_jitter,
                  sensors=SensorParams(noise_sigma=noise_sigma), **world_kwargs)
    drive(world)
    return world
