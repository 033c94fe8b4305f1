"""cocotb module for bench/bench_cosim.py: the raw clock-cycle rate of a design.

Two figures: idle cycles per second (the clock alone, no Python activity), and cycles
per second while every decoder of the coprocessor decodes back to back (started
together through the global START register), each with its last neuron in use so that
every decode scans the whole memory.
"""

import json
import os
import time

import cocotb
from cocotb.triggers import Timer

from mba.decoder.regmap import register_map
from mba.rtlsim.runner import params_from_env
from mba.rtlsim.testbench import DecoderTestbench


@cocotb.test()
async def cycle_rate(dut):
    tb = DecoderTestbench(dut)
    await tb.start()
    n = 20000
    t = time.perf_counter()
    await Timer(n * 10, "ns")
    idle = n / (time.perf_counter() - t)
    k = int(os.environ.get("MBA_DECODERS", "5"))
    p = params_from_env()
    rm = register_map(p)
    for d in range(k):
        base = d * 0x1000
        for name, value in (("TABLE_INDEX", p.neurons - 1), ("TABLE_VALID", 1),
                            ("TABLE_T", 0), ("TABLE_CTRL", 1)):
            assert await tb.write_resp(base + rm.addr(name), value) == 0
    # every decoder: a first input creates neuron 0; later inputs update it
    busy_cycles, t = 0, time.perf_counter()
    for step in range(60):
        assert await tb.write_resp(0xF008, (1 << k) - 1) == 0
        c0 = cocotb.utils.get_sim_time("ns")
        await tb.wait_idle()
        busy_cycles += (cocotb.utils.get_sim_time("ns") - c0) / 10
    busy = busy_cycles / (time.perf_counter() - t)
    with open(os.environ["MBA_RATE_OUT"], "w") as f:
        json.dump({"idle_cycles_per_s": idle, "decoding_cycles_per_s": busy}, f)
