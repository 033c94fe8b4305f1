"""The robot world: a pymunk car with eight range finders, scenarios, metrics, plots.

Public API
----------
World, StepInfo        the world and what one step reports (:mod:`sim.world.world`)
Scenario, load_scenario, builtin_names   scenario files (:mod:`sim.world.scenario`)
RobotParams, SensorParams, URF_NAMES, URF_LAYOUT   the car and its range finders
RunMetrics             run summary (:mod:`sim.world.metrics`)
plot_run, figure_bytes, animate_run  pictures (:mod:`sim.world.plot`, imports
                       matplotlib lazily)
WorldError             the world's user-facing error (:mod:`sim.world.errors`)

Importing this package registers the gymnasium environment ``mba/RobotWorld-v0``
(:class:`sim.world.gym_env.RobotWorldEnv`), so ``gymnasium.make("mba/RobotWorld-v0")``
works after ``import sim.world``; ``gymnasium.make("sim.world:mba/RobotWorld-v0")``
imports it by itself.

The world imports nothing of :mod:`firmware`, :mod:`hdl` or :mod:`sim.cosim` and writes
no files (an import-linter contract in ``pyproject.toml`` checks the first);
:mod:`sim.loop`, :mod:`sim.train` and :mod:`sim.run` join the world, the firmware and
a decoder backend.
"""

from .errors import WorldError
from .metrics import RunMetrics
from .robot import RobotParams
from .scenario import (BUILTIN_SCENARIOS, BUMP_MODES, TASKS, Box, Scenario, Wall,
                       builtin_names, load_scenario, make_scenario, parse_scenario,
                       scenario_from_dict)
from .sensors import FRONT_URFS, URF_LAYOUT, URF_NAMES, SensorParams
from .world import StepInfo, World

__all__ = [
    "World", "StepInfo", "Scenario", "Wall", "Box", "load_scenario", "parse_scenario",
    "scenario_from_dict", "make_scenario", "builtin_names", "BUILTIN_SCENARIOS", "TASKS",
    "BUMP_MODES",
    "RobotParams", "SensorParams", "URF_NAMES", "URF_LAYOUT", "FRONT_URFS", "RunMetrics",
    "plot_run", "figure_bytes", "animate_run", "GYM_ENV_ID", "WorldError",
]

#: The gymnasium id registered on import.
GYM_ENV_ID = "mba/RobotWorld-v0"


def plot_run(*args, **kwargs):
    """See :func:`sim.world.plot.plot_run` (imports matplotlib on first use)."""
    from .plot import plot_run as _plot_run

    return _plot_run(*args, **kwargs)


def figure_bytes(*args, **kwargs):
    """See :func:`sim.world.plot.figure_bytes`."""
    from .plot import figure_bytes as _figure_bytes

    return _figure_bytes(*args, **kwargs)


def animate_run(*args, **kwargs):
    """See :func:`sim.world.plot.animate_run`."""
    from .plot import animate_run as _animate_run

    return _animate_run(*args, **kwargs)


def _register_gym():
    try:
        import gymnasium
    except ImportError:  # gymnasium is a dependency; stay importable without it
        return
    if GYM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ENV_ID, entry_point="sim.world.gym_env:RobotWorldEnv",
                           kwargs={"scenario": "two_rooms"})


_register_gym()
