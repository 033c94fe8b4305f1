"""cocotb module for bench/speed/cosim.py: the raw clock-cycle rate of a design.

Two figures: idle cycles per second (the clock alone, no Python activity), and cycles
per second while every decoder of the coprocessor decodes back to back (started
together through the global START register), each over a full table: every neuron in
use with its own centre, so that every decode scans the whole memory with a new word
each cycle (an event-driven simulator pays for each change), and neuron 0 alone covers
the input (one update a decode).
"""

import json
import os
import time

import cocotb
from cocotb.triggers import Timer

from hdl.contract.params import PR_ONE
from hdl.contract.regmap import register_map
from sim.cosim.runner import params_from_env
from sim.cosim.testbench import DecoderTestbench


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
    commit_next = rm["TABLE_CTRL"].pack(COMMIT=1, NEXT=1)
    top = (1 << p.cw) - 1
    for d in range(k):
        base = d * 0x1000
        assert await tb.write_resp(base + rm.addr("TABLE_INDEX"), 0) == 0
        for j in range(p.neurons):
            # neuron j at (j, j) in input units: only neuron 0 lies within T of S = 0
            c = min(j << p.centre_frac, top)
            for name, value in ([(f"TABLE_C{i}", c) for i in range(p.dims)]
                                + [("TABLE_VALID", 1), ("TABLE_T", 1 << p.centre_frac),
                                   ("TABLE_PR", PR_ONE), ("TABLE_CTRL", commit_next)]):
                assert await tb.write_resp(base + rm.addr(name), value) == 0
    # every decoder: the inputs stay 0, so each decode updates neuron 0
    busy_cycles, t = 0, time.perf_counter()
    for _ in range(60):
        assert await tb.write_resp(0xF008, (1 << k) - 1) == 0
        c0 = cocotb.utils.get_sim_time("ns")
        await tb.wait_idle()
        busy_cycles += (cocotb.utils.get_sim_time("ns") - c0) / 10
    busy = busy_cycles / (time.perf_counter() - t)
    with open(os.environ["MBA_RATE_OUT"], "w") as f:
        json.dump({"idle_cycles_per_s": idle, "decoding_cycles_per_s": busy}, f)
