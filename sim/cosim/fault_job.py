"""Faults on the line of the closed loop over the board top's UART bridge: the agent's
closed loop with the host's SerialBus over cocotbext-uart's models on the board top's
pins (:class:`~.testbench.UartStream`, as ``mba run --backend icarus --uart-divisor D``
runs it), through a faulty line (:class:`~.faults.FaultyStream`), one scenario after
another on one simulated board, reset between them.

:func:`run_fault_job` (in the caller's process) builds the board top for the agent and
runs this module as a cocotb test. Each scenario runs the closed loop for its steps
(or episodes until the host has made so many accesses); it ends recovered (its decoder
digest) or stopped (the error line). Then the line is drained and :func:`.faults.audit`
reads every register and table word over a clean line and compares them with golden
models that had the accesses the host believes done. The records go to the job's
``out`` file as JSON, also when a scenario raises. ``tests/sim/test_serial_faults.py``
and ``bench/soak/serial_faults.py`` run it.
"""

import json
import os
import time
from pathlib import Path

JOB_ENV = "MBA_SERIAL_FAULTS_JOB"

__all__ = ["run_fault_job", "JOB_ENV"]


def run_fault_job(tmp, scenarios, *, steps, sim="icarus", divisor=4, seed=3, config_text=""):
    """Build the board top for the paper's agent (configured by ``config_text``, TOML)
    and run ``scenarios`` (name -> (line faults dict, the host's bit rate over the
    board's, ...), or a dict with ``accesses``); the records, by name."""
    from firmware.declaration import paper_declaration
    from ..loop import agent_config, agent_shapes
    from . import runner
    from .closed_loop import build_top
    tmp = Path(tmp)
    config = tmp / "agent.toml"
    config.write_text(config_text)
    shapes = agent_shapes(agent_config(None, config), paper_declaration())
    built = build_top(sim, shapes, build_root=tmp / "build", uart_divisor=divisor)
    out = tmp / "records.json"
    job = {"out": str(out), "config": str(config), "scenario": "two_rooms", "seed": seed,
           "divisor": divisor, "scenarios": [
               {"name": name, "faults": spec[0], "baud_ratio": spec[1], "steps": steps,
                **(spec[3] if len(spec) > 3 else {})} for name, spec in scenarios.items()]}
    (tmp / "job.json").write_text(json.dumps(job))
    runner.run(built, "sim.cosim.fault_job", test_dir=Path(__file__).parent,
               extra_env={JOB_ENV: str(tmp / "job.json"), **runner.JOB_LOG_ENV})
    return {r["name"]: r for r in json.loads(out.read_text())}


try:
    import cocotb
except ImportError:  # pragma: no cover
    cocotb = None


def run_scenario(sc, job, streams, reset):
    """One scenario of the job (a dict: name, faults, baud_ratio, steps, and optionally
    accesses: episodes one after another, seeds counting up from the job's, until the
    host has made that many accesses); its record."""
    from firmware.agent import Agent, open_coprocessor
    from firmware.declaration import paper_declaration
    from hdl.contract.bridge import SerialBus
    from hdl.contract.errors import MbaError
    from ..loop import agent_config, agent_shapes, run_with_agent
    from .backends import CountingBus
    from .faults import FaultyStream, LineFaults, audit
    reset()
    cfg = agent_config(None, job["config"])
    decl = paper_declaration()
    shapes = agent_shapes(cfg, decl)
    clean = streams[1.0]
    line = FaultyStream(streams[sc.get("baud_ratio", 1.0)], LineFaults.from_dict(sc["faults"]))
    journal = []
    host = SerialBus(line, journal=journal, first_seq=0)
    bus = CountingBus(host)
    record = {"name": sc["name"], "steps": sc["steps"]}
    t0 = time.perf_counter()
    try:
        agent = Agent(open_coprocessor(bus, shapes), cfg, decl)
        digests, steps = [], 0
        while not digests or bus.accesses < sc.get("accesses", 0):
            summary = run_with_agent(agent, job["scenario"], backend="icarus",
                                     seed=job["seed"] + len(digests), steps=sc["steps"],
                                     learn=True, out_dir=None)
            digests.append(summary["decoder_trace_sha256"])
            steps += summary["steps"]
            if sc.get("accesses"):           # a soak: how far it is, now and then
                print(f"{sc['name']}: {bus.accesses:,} of {sc['accesses']:,} accesses, "
                      f"{len(digests)} episodes, {host.stats.retries} retries, "
                      f"{time.perf_counter() - t0:.0f} s", flush=True)
        bus.flush()
        record.update(ended="recovered", digest=digests[0], episodes=len(digests),
                      steps_run=steps)
    except MbaError as exc:
        record.update(ended="stopped", error=str(exc))
    record["wall_s"] = round(time.perf_counter() - t0, 2)
    record["accesses"] = bus.accesses
    record["link"] = host.stats.figures()
    record["faults_done"] = {"to_board": line.to_board.done, "to_host": line.to_host.done,
                             "delayed": line.delayed}
    while clean.read(4096):           # late replies, then quiet
        pass
    t1 = time.perf_counter()
    record["audit"] = audit(SerialBus(clean, first_seq=0x80), shapes, journal, host.in_doubt)
    record["audit_s"] = round(time.perf_counter() - t1, 2)
    record["journal"] = len(journal)
    return record


if cocotb is not None and os.environ.get(JOB_ENV):
    @cocotb.test()
    async def serial_faults(dut):
        from .testbench import DecoderTestbench, UartStream, await_in_simulator, run_sync
        job = json.loads(Path(os.environ[JOB_ENV]).read_text())
        out = Path(job["out"])
        ratios = sorted({1.0} | {sc.get("baud_ratio", 1.0) for sc in job["scenarios"]})
        streams = {r: UartStream(dut, divisor=job["divisor"], baud_ratio=r) for r in ratios}
        tb = DecoderTestbench(dut)
        await tb.start(axi=False, uart=True)

        def reset():
            await_in_simulator(tb.reset())
            for s in streams.values():     # what the other models took from the line
                s.sink.clear()

        def body():
            records = []
            try:
                for sc in job["scenarios"]:
                    records.append(run_scenario(sc, job, streams, reset))
            finally:
                out.write_text(json.dumps(records, indent=1))
            return records

        await run_sync(body)
