"""The closed loop: a :class:`~mba.sim.world.World` driven by the firmware's
:class:`~mba.firmware.agent.Agent`.

The loop knows the agent only by ``agent.step(sensation) -> Decision`` and
``begin_episode`` / ``end_episode``; every decoder access stays inside the agent and its
drivers, so the same :func:`run_episode` runs with decoders on any backend (the golden
model, the Amaranth RTL here, cocotb simulators inside their own process).

::

    from mba.sim import World
    from mba.sim.loop import make_agent, run_episode
    agent = make_agent("model")
    world = World("simple_workspace", seed=0)
    result = run_episode(agent, world)            # learning on, exploration on
    print(result.metrics.summary(), result.agreement)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..backends import open_bus
from ..errors import MbaError
from ..firmware.agent import Agent, check_declarations
from ..firmware.config import AgentConfig
from ..firmware.modules import MBA
from ..firmware.template import Sensation

__all__ = ["TASK_ROOTS", "IN_PROCESS_BACKENDS", "sensation_from_info", "agent_shapes",
           "open_buses", "make_agent", "run_episode", "StepRecord", "EpisodeResult"]

#: The module that drives the wheel for each scenario task.
TASK_ROOTS = {"goal_seeking": "goal_seeking", "cruise": "cruise",
              "safety_ensurance": "safety_ensurance"}
#: Backends :func:`open_buses` can open in this process.
IN_PROCESS_BACKENDS = ("model", "amaranth")


def sensation_from_info(info):
    """The firmware's :class:`~mba.firmware.template.Sensation` of a world ``StepInfo``."""
    return Sensation(tuple(info.readings.tolist()), float(info.alpha),
                     float(info.goal_distance), float(info.phi),
                     reversing=bool(info.reversing), learning_paused=bool(info.learning_paused),
                     restart=bool(info.rewound))


def agent_shapes(config=None, modules=MBA):
    """The decoder shape of each module, in declaration order."""
    config = config if config is not None else AgentConfig()
    return [config.module(d.name, d.dims, d.ranges, k).shape for k, d in enumerate(modules)]


def open_buses(backend, shapes, *, waves=None):
    """One fresh decoder per shape on an in-process backend (``model`` or ``amaranth``)."""
    if backend not in IN_PROCESS_BACKENDS:
        raise MbaError(f"backend {backend!r} cannot run the closed loop in this process; "
                       f"allowed: {', '.join(IN_PROCESS_BACKENDS)}")
    buses = []
    for k, shape in enumerate(shapes):
        vcd = None if waves is None else f"{waves}.{k}.vcd"
        buses.append(open_bus(backend, shape, waves=vcd))
    return buses


def make_agent(backend="model", config=None, modules=MBA, *, waves=None):
    """An :class:`~mba.firmware.agent.Agent` with fresh decoders on ``backend``."""
    config = config if config is not None else AgentConfig()
    modules = tuple(modules)
    check_declarations(modules)
    return Agent(open_buses(backend, agent_shapes(config, modules), waves=waves), config, modules)


@dataclass
class StepRecord:
    """One control step of the loop.

    ``modules`` maps each template that ran to its
    :class:`~mba.firmware.template.ModuleStep`; ``oracle`` each of them to the output
    its reward asks for (0: no preference).
    """

    step: int
    x: float
    y: float
    heading: float
    phi: float
    alpha: float
    goal_distance: float
    readings: tuple
    command: float
    bumped: bool
    reversing: bool
    learning_paused: bool
    modules: dict
    oracle: dict


@dataclass
class EpisodeResult:
    """What one episode did.

    Attributes
    ----------
    metrics : RunMetrics
        The world's summary (reached, steps, bumps, ...).
    root : str
    rewards : dict
        Module -> rewards of the transitions it learned, in order.
    agreement : dict
        Module -> share of the steps it ran where its output equalled its oracle's
        (steps where the oracle had no preference not counted); None if none.
    agree_counts : dict
        Module -> (agreeing steps, counted steps).
    neurons : dict
        Module -> neurons in use at the end.
    trace : list of StepRecord or None
    """

    metrics: object
    root: str
    rewards: dict
    agreement: dict
    agree_counts: dict
    neurons: dict
    trace: list | None = field(default=None)

    def mean_reward(self, name=None):
        r = self.rewards.get(name or self.root, [])
        return sum(r) / len(r) if r else None


def run_episode(agent, world, *, root=None, learn=True, explore=True, record=False,
                reset=True, rng=None, on_step=None):
    """Run one episode of ``world`` with ``agent`` until the world says done.

    Parameters
    ----------
    agent : Agent
    world : World
    root : str, optional
        The module that drives; default from the scenario's task (:data:`TASK_ROOTS`).
    learn, explore : bool
        Passed to :meth:`Agent.step`.
    record : bool
        Keep a :class:`StepRecord` per step in ``result.trace``.
    reset : bool
        Reset the world first (with ``rng`` if given).
    on_step : callable, optional
        ``on_step(info, decision)`` after each agent step.

    Returns
    -------
    EpisodeResult
    """
    root = root or TASK_ROOTS[world.scenario.task]
    info = world.reset(rng=rng) if reset else world.observe()
    agent.begin_episode()
    names = list(agent.templates)
    rewards = {n: [] for n in names}
    agree = {n: [0, 0] for n in names}
    trace = [] if record else None
    senses = agent.config.senses
    oracles = {d.name: d.oracle for d in agent.declarations}
    while not info.done:
        s = sensation_from_info(info)
        d = agent.step(s, root=root, learn=learn, explore=explore)
        orc = {}
        for name, ms in d.steps.items():
            if ms.reward is not None:
                rewards[name].append(ms.reward)
            if ms.weight > 0 and oracles[name] is not None:
                o = oracles[name](s, senses)
                orc[name] = o
                if o:
                    agree[name][1] += 1
                    agree[name][0] += ms.y == o
        if record:
            trace.append(StepRecord(info.step, info.x, info.y, info.heading, info.phi,
                                    info.alpha, info.goal_distance, s.readings, d.y,
                                    info.bumped, info.reversing, info.learning_paused,
                                    d.steps, orc))
        if on_step is not None:
            on_step(info, d)
        info = world.step(d.y)
    agent.end_episode(sensation_from_info(info), learn=learn)
    agreement = {n: (a / c if c else None) for n, (a, c) in agree.items()}
    return EpisodeResult(world.metrics(), root, rewards, agreement,
                         {n: tuple(v) for n, v in agree.items()}, agent.neurons_used(), trace)
