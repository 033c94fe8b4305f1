"""``mba run``: one closed-loop run of the whole agent, on any decoder backend.

The world and the firmware always run in the same process as the decoders: here
for the ``model`` and ``amaranth`` backends, inside a cocotb simulation of the
coprocessor's Verilog for ``icarus`` and ``verilator`` (:mod:`mba.rtlsim.closed_loop`,
which calls :func:`run_with_agent` there). Outputs, in the run directory:

``summary.json``  scenario, backend, seed, task, reached_goal, steps, bumps,
                  path_length_cm, min_clearance_cm, final_goal_distance_cm,
                  categories (neurons per module), decoder_trace_sha256, wall_s,
                  steps_per_s, and the decoder cycles and bus accesses per step
``trace.csv``     one row per step: pose, wheel angle, the eight readings, each
                  module's y, reward and active count
``trajectory.png`` the track in the style of the paper's Fig. 8
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
from pathlib import Path

from ..errors import MbaError
from ..fileio import atomic_write_text
from ..firmware.driver import run_ops

__all__ = ["BACKENDS", "run", "run_with_agent", "DecoderDigest"]

BACKENDS = ("model", "amaranth", "icarus", "verilator")
URFS = "ABCDEFGH"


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

    def hexdigest(self):
        return self._h.hexdigest()


def _trace_csv(trace, names):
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
                   out_dir=None, progress=False, bus_counter=None, cycle_counter=None):
    """Run one episode of ``scenario`` with ``agent`` and write the run's outputs.

    ``bus_counter`` and ``cycle_counter`` are callables returning the bus accesses and
    the simulated clock cycles so far (hardware backends), for the per-step figures.

    Returns
    -------
    dict
        The summary (also written to ``out_dir/summary.json``).
    """
    from .loop import run_episode
    from .plot import plot_run
    from .scenario import load_scenario
    from .world import World
    sc = load_scenario(scenario)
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
    result = run_episode(agent, world, learn=learn, record=True, on_step=on_step)
    wall = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    m = result.metrics
    n_steps = max(1, m.steps)
    summary = {
        "scenario": sc.name, "backend": backend, "seed": seed, "task": sc.task,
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
    if out_dir is not None:
        out = Path(out_dir)
        names = list(agent.templates)
        atomic_write_text(out / "trace.csv", _trace_csv(result.trace, names))
        plot_run(out=out / "trajectory.png", world=world,
                 title=f"{sc.description}\n{backend}, seed {seed}: "
                       f"{'reached' if m.reached_goal else 'not reached'} in {m.steps} steps, "
                       f"{m.bumps} bumps")
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary


class CountingBus:
    """Counts the register accesses that pass through to ``bus``."""

    def __init__(self, bus):
        self.bus = bus
        self.accesses = 0

    def read(self, addr):
        self.accesses += 1
        return self.bus.read(addr)

    def write(self, addr, data, strb=0xF):
        self.accesses += 1
        return self.bus.write(addr, data, strb)

    def wait_idle(self):
        self.bus.wait_idle()

    def batch(self, ops):
        self.accesses += sum(op[0] != "wait" for op in ops)
        return run_ops(self.bus, ops)


def load_agent_state(agent, checkpoint):
    """Restore a checkpoint into ``agent`` (the paper's copy from simulation to robot)."""
    from ..firmware.checkpoint import load_checkpoint, restore
    restore(agent, load_checkpoint(checkpoint))


def agent_config(checkpoint=None, config=None):
    """The agent configuration: a config file's, else the checkpoint's, else defaults."""
    from ..firmware.config import AgentConfig, load_config
    if config is not None:
        return load_config(config)
    if checkpoint is not None:
        from ..firmware.checkpoint import load_checkpoint
        return load_checkpoint(checkpoint).config
    return AgentConfig()


def run(scenario, backend="model", *, seed=0, checkpoint=None, config=None, steps=None,
        learn=True, waves=False, out_dir="runs/run", progress=True, build_dir=None):
    """One closed-loop run; returns the summary dict (see the module docstring)."""
    if backend not in BACKENDS:
        raise MbaError(f"unknown backend {backend!r}: choose one of {', '.join(BACKENDS)}")
    if checkpoint is not None and not Path(checkpoint).exists():
        raise MbaError(f"checkpoint {checkpoint} does not exist")
    if backend in ("icarus", "verilator"):
        from ..rtlsim.closed_loop import run_job
        return run_job(backend, scenario, seed=seed, checkpoint=checkpoint, config=config,
                       steps=steps, learn=learn, waves=waves, out_dir=out_dir,
                       build_dir=build_dir)
    from .loop import agent_shapes, open_buses
    from ..firmware.agent import Agent
    cfg = agent_config(checkpoint, config)
    buses = [CountingBus(b) for b in open_buses(
        backend, agent_shapes(cfg), waves=str(Path(out_dir) / "waves") if waves else None)]
    agent = Agent(buses, cfg)
    if checkpoint is not None:
        load_agent_state(agent, checkpoint)
    try:
        return run_with_agent(agent, scenario, backend=backend, seed=seed, steps=steps,
                              learn=learn, out_dir=out_dir, progress=progress,
                              bus_counter=lambda: sum(b.accesses for b in buses))
    finally:
        for b in buses:
            close = getattr(b.bus, "close", None)
            if close:
                close()
