"""The robot world: a pymunk car with eight range finders, scenarios, metrics, plots.

Public API
----------
World, StepInfo        the world and what one step reports (:mod:`mba.sim.world`)
Scenario, load_scenario, builtin_names   scenario files (:mod:`mba.sim.scenario`)
RobotParams, SensorParams, URF_NAMES, URF_LAYOUT   the car and its range finders
RunMetrics             run summary (:mod:`mba.sim.metrics`)
ReferencePolicy        hand-coded oracle controller (:mod:`mba.sim.reference`)
plot_run, animate_run  pictures (:mod:`mba.sim.plot`, imports matplotlib lazily)

Importing this package registers the gymnasium environment ``mba/RobotWorld-v0``
(:class:`mba.sim.gym_env.RobotWorldEnv`), so ``gymnasium.make("mba/RobotWorld-v0")``
works after ``import mba.sim``; ``gymnasium.make("mba.sim:mba/RobotWorld-v0")`` imports
it by itself.

The world itself imports nothing of :mod:`mba.firmware`, :mod:`mba.hdl` or
:mod:`mba.decoder`; :mod:`mba.sim.loop`, :mod:`mba.sim.train` and :mod:`mba.sim.run`
join the world, the firmware and a decoder backend (import them explicitly).
"""

from .metrics import RunMetrics
from .reference import ReferencePolicy
from .robot import RobotParams
from .scenario import (BUILTIN_SCENARIOS, BUMP_MODES, TASKS, Box, Scenario, Wall,
                       builtin_names, load_scenario, make_scenario, parse_scenario,
                       scenario_from_dict)
from .sensors import FRONT_URFS, URF_LAYOUT, URF_NAMES, SensorParams
from .world import StepInfo, World

__all__ = [
    "World", "StepInfo", "Scenario", "Wall", "Box", "load_scenario", "parse_scenario",
    "scenario_from_dict", "make_scenario", "builtin_names", "BUILTIN_SCENARIOS", "TASKS", "BUMP_MODES",
    "RobotParams", "SensorParams", "URF_NAMES", "URF_LAYOUT", "FRONT_URFS", "RunMetrics",
    "ReferencePolicy", "plot_run", "animate_run", "GYM_ENV_ID",
]

#: The gymnasium id registered on import.
GYM_ENV_ID = "mba/RobotWorld-v0"


def plot_run(*args, **kwargs):
    """See :func:`mba.sim.plot.plot_run` (imports matplotlib on first use)."""
    from .plot import plot_run as _plot_run

    return _plot_run(*args, **kwargs)


def animate_run(*args, **kwargs):
    """See :func:`mba.sim.plot.animate_run`."""
    from .plot import animate_run as _animate_run

    return _animate_run(*args, **kwargs)


def _register_gym():
    try:
        import gymnasium
    except ImportError:  # gymnasium is a dependency; stay importable without it
        return
    if GYM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ENV_ID, entry_point="mba.sim.gym_env:RobotWorldEnv",
                           kwargs={"scenario": "two_rooms"})


_register_gym()
