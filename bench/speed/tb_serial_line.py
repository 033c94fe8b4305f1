"""cocotb module of ``bench/speed/serial.py``: the host's SerialBus over cocotbext-uart's
models on the board top's pins (:class:`sim.cosim.testbench.UartStream`), three
workloads one after another, each timed in simulated clock cycles and in wall time,
with the bytes it put on the line both ways (:class:`hdl.contract.bridge.LinkStats`):

``bulk``    decoder 0's whole table written and read back (the driver's write_table and
            read_table: writes queued into full frames, reads in one batch)
``single``  reads one at a time, each in its own frame (no batching)
``loop``    the agent's closed loop (``two_rooms``, seed 3, learning on)
"""

import json
import os
import time
from pathlib import Path

JOB_ENV = "MBA_SERIAL_LINE_JOB"

try:
    import cocotb
except ImportError:  # pragma: no cover
    cocotb = None


def _measure(name, fn, host, bus, cycles):
    s0, a0, c0, t0 = (host.stats.bytes_out + host.stats.bytes_in, bus.accesses, cycles(),
                      time.perf_counter())
    steps = fn()
    host.flush()
    return {"workload": name, "accesses": bus.accesses - a0, "steps": steps,
            "line_bytes": host.stats.bytes_out + host.stats.bytes_in - s0,
            "cycles": cycles() - c0, "wall_s": time.perf_counter() - t0}


if cocotb is not None and os.environ.get(JOB_ENV):
    @cocotb.test()
    async def serial_line(dut):
        from cocotb.utils import get_sim_time

        from firmware.agent import Agent, open_coprocessor
        from firmware.declaration import paper_declaration
        from hdl.contract.bridge import SerialBus
        from sim.cosim.backends import CountingBus
        from sim.cosim.testbench import CLOCK_NS, DecoderTestbench, UartStream, run_sync
        from sim.loop import agent_config, agent_shapes, run_with_agent
        job = json.loads(Path(os.environ[JOB_ENV]).read_text())
        uart = UartStream(dut, divisor=job["divisor"])
        await DecoderTestbench(dut).start(axi=False, uart=True)

        def cycles():
            return get_sim_time("ns") / CLOCK_NS

        def body():
            host = SerialBus(uart, first_seq=0)
            bus = CountingBus(host)
            cfg = agent_config(None, None)
            decl = paper_declaration()
            agent = Agent(open_coprocessor(bus, agent_shapes(cfg, decl)), cfg, decl)
            drv = agent.templates[decl.modules[0].name].driver
            table = drv.read_table()

            def bulk():
                drv.write_table(table)
                drv.read_table()

            def single():
                for _ in range(job["single"]):
                    drv.read("ID")

            def loop():
                return run_with_agent(agent, "two_rooms", backend="serial", seed=3,
                                      steps=job["steps"], learn=True)["steps"]

            rows = [_measure(n, f, host, bus, cycles)
                    for n, f in (("bulk", bulk), ("single", single), ("loop", loop))]
            Path(job["out"]).write_text(json.dumps(rows))

        await run_sync(body)
