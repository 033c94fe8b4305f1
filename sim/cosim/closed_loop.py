"""``mba run --backend icarus|verilator``: the closed loop inside a cocotb simulation
of the coprocessor (one decoder per behaviour module).

:func:`run_job` (in the CLI's process) builds the coprocessor's Verilog for the
agent's decoder shapes and runs this module as a cocotb test. In the simulator's
process the world and the firmware run in a greenlet (:func:`~.testbench.run_sync`);
the firmware reaches the RTL only through its drivers, over the AXI4-Lite bus model
(:class:`~.testbench.RegisterManager`, one awaited edge a transaction and one visit to
the simulator a decode), at the decoders' bases
k * 0x1000 (:func:`sim.loop.run_with_agent` does the rest and writes the outputs).

With ``uart_divisor`` the simulated top is the board's instead
(:class:`hdl.rtl.bridge.BridgeTop`, the same RTL as on the board but for its clock
cycles a bit): the firmware reaches it through the host's
:class:`~hdl.contract.bridge.SerialBus` over cocotbext-uart's models on its ``rx``
and ``tx`` pins (:class:`~.testbench.UartStream`), after the checks a board gets
(:func:`firmware.agent.open_coprocessor`), as ``mba run --backend serial`` does.
"""

import json
import os
import shutil
import tempfile
from pathlib import Path

JOB_ENV = "MBA_RUN_JOB"
TOPLEVEL = "mba_coprocessor"
#: The top module of the board top's Verilog (:func:`hdl.flow.verilog.bridge_verilog`).
BRIDGE_TOPLEVEL = "mba_bridge"


def build_name(shapes, uart_divisor=None):
    """The build directory's name of a coprocessor of ``shapes`` (behind the UART bridge
    with ``uart_divisor``)."""
    from . import runner
    head = "coprocessor" if uart_divisor is None else f"bridge-D{uart_divisor}"
    name = f"{head}-" + "-".join(runner.shape_id(p) for p in shapes)
    if len(name) > 120:
        import hashlib
        name = f"{head}-" + hashlib.sha256(name.encode()).hexdigest()[:16]
    return name


def build_top(sim, shapes, *, build_root, waves=False, rewrite="proven", uart_divisor=None):
    """Build the coprocessor of ``shapes`` for ``sim`` (:func:`.runner.build`, the clock in
    the HDL): its AXI4-Lite port, or the board top with ``uart_divisor`` clock cycles a
    UART bit."""
    from hdl.contract.fileio import atomic_write_text
    from hdl.flow.verilog import bridge_verilog, write_coprocessor_verilog
    from . import runner
    if uart_divisor is None:
        top = TOPLEVEL
        def write(path):
            write_coprocessor_verilog(path, shapes, name=top)
    else:
        runner.uart_baud(uart_divisor)    # a divisor the UART models can time: before a build
        top = BRIDGE_TOPLEVEL
        def write(path):
            atomic_write_text(path, bridge_verilog(shapes, divisor=uart_divisor, name=top))
    return runner.build(shapes[0], sim, build_root=Path(build_root), waves=waves,
                        toplevel=top, name=build_name(shapes, uart_divisor), hdl_clock=True,
                        rewrite=rewrite, verilog_fn=write)


def run_job(sim, scenario, *, seed, checkpoint, config, agent, shapes, steps, learn, waves,
            out_dir, build_dir=None, rewrite="proven", uart_divisor=None):
    """The closed loop of ``agent`` (a Declaration) on a coprocessor of ``shapes`` (one
    decoder per declared module, :func:`sim.run.run` resolves both); ``checkpoint`` and
    ``config`` are the paths the simulation's process loads again. ``uart_divisor``:
    over the board top's UART bridge, that many clock cycles a bit (module docstring)."""
    from firmware.declaration import Declaration
    from hdl.contract.errors import MbaError
    from hdl.contract.fileio import atomic_write_text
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
            "agent": agent.to_dict(), "agent_source": agent.source,
            "uart_divisor": uart_divisor}))
        built = build_top(sim, shapes, build_root=build_dir or tmp, waves=waves,
                          rewrite=rewrite, uart_divisor=uart_divisor)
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
        # which Verilog ran: mba verilog --top coprocessor's file (by its digest; the
        # board top's with a UART), and the text the simulator compiled (the same with
        # --sim-verilog exact)
        summary = json.loads(result.read_text())
        summary.update(verilog_sha256=built.generated_sha256,
                       simulated_verilog=built.rewrite,
                       simulated_sha256=built.simulated_sha256)
        if uart_divisor is not None:
            summary["uart_divisor"] = uart_divisor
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

        from firmware.agent import Agent, open_coprocessor
        from firmware.declaration import declaration_from_dict
        from hdl.contract.errors import MbaError
        from hdl.contract.fileio import atomic_write_text
        from ..loop import agent_config, agent_shapes, load_agent_state, run_with_agent
        from .testbench import CLOCK_NS, run_firmware
        job = json.loads(Path(os.environ[JOB_ENV]).read_text())
        uart = job["uart_divisor"]

        def body(bus):
            try:
                cfg = agent_config(job["checkpoint"], job["config"])
                decl = declaration_from_dict(job["agent"], job["agent_source"])
                decoders = bus
                if uart is not None:       # what answers is checked, as a board is
                    try:
                        decoders = open_coprocessor(bus, agent_shapes(cfg, decl))
                    except MbaError as exc:
                        raise MbaError(f"the simulated board: {exc}") from None
                agent = Agent(decoders, cfg, decl)
                if job["checkpoint"]:
                    load_agent_state(agent, job["checkpoint"])
                summary = run_with_agent(
                    agent, job["scenario"], backend=job["backend"], seed=job["seed"],
                    steps=job["steps"], learn=job["learn"], out_dir=job["out_dir"],
                    bus_counter=lambda: bus.accesses,
                    cycle_counter=lambda: get_sim_time("ns") / CLOCK_NS)
                if uart is not None:
                    bus.flush()            # the last writes, before the simulation ends
            except MbaError as exc:        # the caller's one line
                atomic_write_text(job["error"], str(exc))
                raise
            atomic_write_text(job["result"], json.dumps(summary))
            return summary

        await run_firmware(dut, body, uart_divisor=uart)
