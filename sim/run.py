"""``mba run``: one closed-loop run of the whole agent, on any decoder backend.

The world and the firmware always run in the same process as the decoders: here
for the ``model`` and ``amaranth`` backends, inside a cocotb simulation of the
coprocessor's Verilog for ``icarus`` and ``verilator`` (:mod:`sim.cosim.closed_loop`,
which calls :func:`sim.loop.run_with_agent` there). Outputs, in the run directory:

``summary.json``  scenario, backend, seed, task, agent (the declaration's name),
                  reached_goal, steps, bumps, path_length_cm, min_clearance_cm,
                  final_goal_distance_cm, categories (neurons per module),
                  decoder_trace_sha256, wall_s, steps_per_s, and the decoder cycles
                  and bus accesses per step; on icarus and verilator also
                  verilog_sha256 (of ``mba verilog --top coprocessor``'s file for the
                  agent), simulated_verilog and simulated_sha256 (what was compiled)
``trace.csv``     one row per step: pose, wheel angle, the eight readings, each
                  module's y, reward and active count
``trajectory.png`` the track in the style of the paper's Fig. 8
"""

from __future__ import annotations

from pathlib import Path

from firmware.agent import Agent
from firmware.checkpoint import load_checkpoint
from hdl.contract.errors import MbaError
from .cosim.backends import BACKENDS, CountingBus, open_buses
from .loop import agent_config, agent_modules, agent_shapes, load_agent_state, run_with_agent

__all__ = ["run"]


def run(scenario, backend="model", *, seed=0, checkpoint=None, config=None, agent=None,
        steps=None, learn=True, waves=False, out_dir="runs/run", progress=True,
        build_dir=None, rewrite="proven"):
    """One closed-loop run; returns the summary dict (see the module docstring).

    ``agent``: the declaration (a built-in name, a file or a Declaration; default the
    checkpoint's, else the paper's). ``rewrite``: the Verilog the cocotb backends
    simulate (:data:`hdl.verilog.REWRITES`; the default, ``proven``, is equivalent to
    ``mba verilog``'s by a yosys proof)."""
    if backend not in BACKENDS:
        raise MbaError(f"unknown backend {backend!r}: choose one of {', '.join(BACKENDS)}")
    if checkpoint is not None and not Path(checkpoint).exists():
        raise MbaError(f"checkpoint {checkpoint} does not exist")
    ck = None if checkpoint is None else load_checkpoint(checkpoint)     # read once
    decl = agent_modules(agent, ck)
    cfg = agent_config(ck, config)
    shapes = agent_shapes(cfg, decl)
    if backend in ("icarus", "verilator"):
        from .cosim.closed_loop import run_job
        # the agent set up on the model first: a mismatch of the declaration, the
        # configuration and the checkpoint is one line before any build
        probe = Agent(open_buses("model", shapes), cfg, decl)
        if ck is not None:
            load_agent_state(probe, ck)
        return run_job(backend, scenario, seed=seed, checkpoint=checkpoint, config=config,
                       agent=decl, shapes=shapes, steps=steps, learn=learn, waves=waves,
                       out_dir=out_dir, build_dir=build_dir, rewrite=rewrite)
    buses = [CountingBus(b) for b in open_buses(
        backend, shapes, waves=str(Path(out_dir) / "waves") if waves else None)]
    agent = Agent(buses, cfg, decl)
    if ck is not None:
        load_agent_state(agent, ck)
    try:
        return run_with_agent(agent, scenario, backend=backend, seed=seed, steps=steps,
                              learn=learn, out_dir=out_dir, progress=progress,
                              bus_counter=lambda: sum(b.accesses for b in buses))
    finally:
        for b in buses:
            close = getattr(b.bus, "close", None)
            if close:
                close()
