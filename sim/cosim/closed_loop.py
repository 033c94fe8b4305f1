"""``mba run --backend icarus|verilator``: the closed loop inside a cocotb simulation
of the coprocessor (one decoder per behaviour module).

:func:`run_job` (in the CLI's process) builds the coprocessor's Verilog for the
agent's decoder shapes and runs this module as a cocotb test. In the simulator's
process the world and the firmware run in a greenlet (:func:`~.testbench.run_sync`);
the firmware reaches the RTL only through its drivers, over the AXI4-Lite bus model
(:class:`~.testbench.RegisterManager`, one awaited edge a transaction and one visit to
the simulator a decode), at the decoders' bases
k * 0x1000 (:func:`sim.loop.run_with_agent` does the rest and writes the outputs).
"""

import json
import os
import shutil
import tempfile
from pathlib import Path

JOB_ENV = "MBA_RUN_JOB"
TOPLEVEL = "mba_coprocessor"


def run_job(sim, scenario, *, seed, checkpoint, config, agent, shapes, steps, learn, waves,
            out_dir, build_dir=None, rewrite="proven"):
    """The closed loop of ``agent`` (a Declaration) on a coprocessor of ``shapes`` (one
    decoder per declared module, :func:`sim.run.run` resolves both); ``checkpoint`` and
    ``config`` are the paths the simulation's process loads again."""
    from firmware.declaration import Declaration
    from hdl.contract.errors import MbaError
    from hdl.contract.fileio import atomic_write_text
    from hdl.verilog import write_coprocessor_verilog
    from . import runner
    if not isinstance(agent, Declaration):
        raise MbaError(f"backend {sim}: the agent must be a declaration (a file or a "
                       "built-in name), not Python declarations: the simulation's process "
                       "loads it from its data")
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    scen = str(Path(scenario).resolve()) if Path(scenario).suffix == ".toml" else scenario
    with tempfile.TemporaryDirectory(prefix="mba-run-") as tmp:
        job = Path(tmp) / "job.json"
        result, error = Path(tmp) / "result.json", Path(tmp) / "error.txt"
        job.write_text(json.dumps({
            "result": str(result), "error": str(error),
            "scenario": scen, "seed": seed,
            "checkpoint": str(Path(checkpoint).resolve()) if checkpoint else None,
            "config": str(Path(config).resolve()) if config else None,
            "steps": steps, "learn": learn, "out_dir": str(out), "backend": sim,
            "agent": agent.to_dict(), "agent_source": agent.source}))
        name = "coprocessor-" + "-".join(runner.shape_id(p) for p in shapes)
        if len(name) > 120:
            import hashlib
            name = "coprocessor-" + hashlib.sha256(name.encode()).hexdigest()[:16]
        built = runner.build(shapes[0], sim, build_root=Path(build_dir or tmp), waves=waves,
                             toplevel=TOPLEVEL, name=name, hdl_clock=True, rewrite=rewrite,
                             verilog_fn=lambda p: write_coprocessor_verilog(p, shapes,
                                                                            name=TOPLEVEL))
        try:
            runner.run(built, "sim.cosim.closed_loop", test_dir=Path(__file__).parent,
                       extra_env={JOB_ENV: str(job), **runner.JOB_LOG_ENV},
                       waves=waves)
        except SystemExit:
            if error.exists():          # the job's own one line
                raise MbaError(error.read_text().strip()) from None
            raise MbaError(f"the {sim} co-simulation failed; its log is above") from None
        # the job says how it ended, whatever the runner made of it
        if error.exists():
            raise MbaError(error.read_text().strip())
        if not result.exists():
            raise MbaError(f"the {sim} co-simulation wrote no result; its log is above")
        if waves:
            for f in sorted(Path(built.build_dir).glob("*.fst")) + \
                    sorted(Path(built.build_dir).glob("*.vcd")):
                shutil.copyfile(f, out / f.name)
        # which Verilog ran: mba verilog --top coprocessor's file (by its digest), and
        # the text the simulator compiled (the same with --sim-verilog exact)
        summary = json.loads(result.read_text())
        summary.update(verilog_sha256=built.generated_sha256,
                       simulated_verilog=built.rewrite,
                       simulated_sha256=built.simulated_sha256)
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
        return summary


try:
    import cocotb
except ImportError:  # pragma: no cover
    cocotb = None

if cocotb is not None and os.environ.get(JOB_ENV):
    @cocotb.test()
    async def closed_loop(dut):
        from cocotb.utils import get_sim_time

        from firmware.agent import Agent
        from firmware.declaration import declaration_from_dict
        from hdl.contract.errors import MbaError
        from hdl.contract.fileio import atomic_write_text
        from ..loop import agent_config, load_agent_state, run_with_agent
        from .testbench import CLOCK_NS, run_firmware
        job = json.loads(Path(os.environ[JOB_ENV]).read_text())

        def body(bus):
            try:
                cfg = agent_config(job["checkpoint"], job["config"])
                agent = Agent(bus, cfg, declaration_from_dict(job["agent"],
                                                              job["agent_source"]))
                if job["checkpoint"]:
                    load_agent_state(agent, job["checkpoint"])
                summary = run_with_agent(
                    agent, job["scenario"], backend=job["backend"], seed=job["seed"],
                    steps=job["steps"], learn=job["learn"], out_dir=job["out_dir"],
                    bus_counter=lambda: bus.accesses,
                    cycle_counter=lambda: get_sim_time("ns") / CLOCK_NS)
            except MbaError as exc:        # the caller's one line
                atomic_write_text(job["error"], str(exc))
                raise
            atomic_write_text(job["result"], json.dumps(summary))
            return summary

        await run_firmware(dut, body)
