"""The closed loop: a :class:`~sim.world.world.World` driven by the firmware's
:class:`~firmware.agent.Agent`.

The loop knows the agent only by ``agent.step(sensation) -> Decision`` and
``begin_episode`` / ``end_episode``; every decoder access stays inside the agent and its
drivers, so the same :func:`run_episode` runs with decoders on any backend (the golden
model, the Amaranth RTL here, cocotb simulators inside their own process). The loop
opens no decoder itself: the agent comes with its buses
(:func:`sim.cosim.backends.make_agent` in this process, :mod:`sim.cosim.closed_loop`
inside a simulator).

::

    from sim.cosim.backends import make_agent
    from sim.loop import run_episode
    from sim.world import World
    agent = make_agent("model")
    world = World("simple_workspace", seed=0)
    result = run_episode(agent, world)            # learning on, exploration on
    print(result.metrics.summary(), result.agreement)

:func:`run_with_agent` is one recorded episode of ``mba run`` with its outputs
(``summary.json``, ``trace.csv``, ``trajectory.png``; :mod:`sim.run`), whichever
process the decoders are in.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from firmware.checkpoint import load_checkpoint, restore
from firmware.config import AgentConfig, load_config
from firmware.declaration import declared_modules, load_declaration, paper_declaration
from firmware.template import Sensation
from hdl.contract.errors import MbaError
from hdl.contract.fileio import atomic_write_bytes, atomic_write_text
from .world.scenario import load_scenario
from .world.world import World

__all__ = ["WHOLE_AGENT_TASK", "task_root", "sensation_from_info", "agent_shapes",
           "agent_modules", "run_episode", "StepRecord", "EpisodeResult", "DecoderDigest",
           "trace_csv", "run_with_agent", "load_agent_state", "agent_config"]

#: The eight range finders, in the order of ``trace.csv``'s columns.
URFS = "ABCDEFGH"
#: The scenario task that runs the whole agent from its declared root; every other
#: task (goal_seeking, cruise) runs the module of its name alone.
WHOLE_AGENT_TASK = "safety_ensurance"


def task_root(agent, task):
    """The module that drives the wheel for a scenario's ``task``."""
    if task == WHOLE_AGENT_TASK:
        return agent.root
    if task not in agent.by_name:
        raise MbaError(f"the scenario's task {task!r} runs module {task!r} alone, which this "
                       f"agent does not have; its modules: {', '.join(agent.by_name)}")
    return task


def sensation_from_info(info):
    """The firmware's :class:`~firmware.template.Sensation` of a world ``StepInfo``."""
    return Sensation(tuple(info.readings.tolist()), float(info.alpha),
                     float(info.goal_distance), float(info.phi),
                     reversing=bool(info.reversing), learning_paused=bool(info.learning_paused),
                     restart=bool(info.rewound))


def agent_modules(agent=None, checkpoint=None):
    """The agent to build: ``agent`` (a built-in name, a declaration file, a
    :class:`~firmware.declaration.Declaration` or Python declarations), else the one
    the checkpoint (a path or a loaded one) was trained with, else the paper's."""
    if agent is not None:
        if isinstance(agent, (str, Path)):
            return load_declaration(agent)
        return agent
    declaration = None if checkpoint is None else _loaded(checkpoint).declaration
    return paper_declaration() if declaration is None else declaration


def agent_shapes(config=None, modules=None):
    """The decoder shape of each module, in declaration order (``modules``: a
    Declaration or Python declarations; default the paper's)."""
    config = config if config is not None else AgentConfig()
    return [config.module_of(d, k).shape for k, d in enumerate(declared_modules(modules))]


@dataclass
class StepRecord:
    """One control step of the loop.

    ``modules`` maps each template that ran to its
    :class:`~firmware.template.ModuleStep`; ``oracle`` each of them to the output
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
        The module that drives; default from the scenario's task (:func:`task_root`).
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
    root = root or task_root(agent, world.scenario.task)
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


class DecoderDigest:
    """SHA-256 over every decoder output of every step, in a fixed text form."""

    def __init__(self):
        self._h = hashlib.sha256()
        self.decodes = 0

    def add(self, step, decision):
        for name, ms in decision.steps.items():
            created = -1 if ms.created is None else ms.created
            pruned = -1 if ms.pruned is None else ms.pruned
            line = (f"{step} {name} {','.join(map(str, ms.active))} {created} {pruned} "
                    f"{int(ms.full)}\n")
            self._h.update(line.encode())
            self.decodes += 1

    def add_step(self, info, decision):
        """:meth:`add` as :func:`run_episode`'s ``on_step`` callback."""
        self.add(info.step, decision)

    def hexdigest(self):
        return self._h.hexdigest()


def trace_csv(trace, names):
    """``trace.csv`` of a recorded episode: one row per :class:`StepRecord`, with the
    output, reward and active count of each module in ``names``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["step", "x_cm", "y_cm", "heading_deg", "phi_deg", "alpha_deg", "goal_distance_cm",
            *[f"urf_{u}_cm" for u in URFS], "command", "bumped", "reversing", "learning_paused"]
    for n in names:
        head += [f"{n}_y", f"{n}_reward", f"{n}_active"]
    w.writerow(head)
    for r in trace:
        row = [r.step, f"{r.x:.2f}", f"{r.y:.2f}", f"{r.heading:.2f}", f"{r.phi:.1f}",
               f"{r.alpha:.2f}", f"{r.goal_distance:.2f}", *[f"{v:.1f}" for v in r.readings],
               f"{r.command:.3f}", int(r.bumped), int(r.reversing), int(r.learning_paused)]
        for n in names:
            ms = r.modules.get(n)
            if ms is None:
                row += ["", "", ""]
            else:
                row += [f"{ms.y:g}", "" if ms.reward is None else f"{ms.reward:g}",
                        len(ms.active)]
        w.writerow(row)
    return buf.getvalue()


def run_with_agent(agent, scenario, *, backend, seed=0, steps=None, learn=True,
                   out_dir=None, progress=False, bus_counter=None, cycle_counter=None,
                   details=None):
    """Run one episode of ``scenario`` with ``agent`` and write the run's outputs.

    ``bus_counter`` and ``cycle_counter`` are callables returning the bus accesses and
    the simulated clock cycles so far (hardware backends), for the per-step figures.
    ``details``: more entries of the summary (a board's serial port, say), or a function
    that returns them at the end of the run.

    Returns
    -------
    dict
        The summary (also written to ``out_dir/summary.json``).
    """
    from .world.plot import figure_bytes, plot_run
    sc = load_scenario(scenario)
    root = task_root(agent, sc.task)          # before the bar: a bad task is one line
    world = World(sc, seed=seed, max_steps=steps)
    digest = DecoderDigest()
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=world.max_steps if hasattr(world, "max_steps") else None,
                   desc=f"{sc.name} on {backend}", unit="step", leave=False)

    def on_step(info, decision):
        digest.add(info.step, decision)
        if bar is not None:
            bar.update(1)

    bus0 = bus_counter() if bus_counter else None
    cyc0 = cycle_counter() if cycle_counter else None
    t0 = time.perf_counter()
    try:
        result = run_episode(agent, world, root=root, learn=learn, record=True,
                             on_step=on_step)
    finally:
        if bar is not None:             # erased, also when the run fails: its error line
            bar.close()                 # then starts a line of its own
    wall = time.perf_counter() - t0
    m = result.metrics
    n_steps = max(1, m.steps)
    summary = {
        "scenario": sc.name, "backend": backend, "seed": seed, "task": sc.task,
        "agent": agent.declaration.name if agent.declaration else "python",
        "learning": bool(learn),
        "reached_goal": bool(m.reached_goal), "steps": int(m.steps), "bumps": int(m.bumps),
        "path_length_cm": round(float(m.path_length), 2),
        "min_clearance_cm": round(float(m.min_clearance), 2),
        "final_goal_distance_cm": round(float(m.final_goal_distance), 2),
        "categories": {k: int(v) for k, v in result.neurons.items()},
        "decoder_trace_sha256": digest.hexdigest(),
        "decodes": digest.decodes,
        "wall_s": round(wall, 3),
        "steps_per_s": round(m.steps / wall, 1) if wall > 0 else None,
    }
    if cycle_counter:
        summary["cycles_per_step"] = round((cycle_counter() - cyc0) / n_steps, 1)
    if bus_counter:
        summary["bus_accesses_per_step"] = round((bus_counter() - bus0) / n_steps, 1)
    summary.update((details() if callable(details) else details) or {})
    if out_dir is not None:
        out = Path(out_dir)
        names = list(agent.templates)
        atomic_write_text(out / "trace.csv", trace_csv(result.trace, names))
        fig = plot_run(world=world,
                       title=f"{sc.description}\n{backend}, seed {seed}: "
                             f"{'reached' if m.reached_goal else 'not reached'} in "
                             f"{m.steps} steps, {m.bumps} bumps")
        atomic_write_bytes(out / "trajectory.png", figure_bytes(fig, "png"))
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary


def _loaded(checkpoint):
    """A :class:`~firmware.checkpoint.Checkpoint` from a path, or as it is."""
    return load_checkpoint(checkpoint) if isinstance(checkpoint, (str, Path)) else checkpoint


def load_agent_state(agent, checkpoint):
    """Restore a checkpoint (a path or a loaded one) into ``agent`` (the paper's copy
    from simulation to robot)."""
    restore(agent, _loaded(checkpoint))


def agent_config(checkpoint=None, config=None):
    """The agent configuration: a config file's, else the checkpoint's (a path or a
    loaded one), else defaults."""
    if config is not None:
        return load_config(config)
    if checkpoint is not None:
        return _loaded(checkpoint).config
    return AgentConfig()
