"""cocotb tests of the generated ARM decoder Verilog, under Icarus or Verilator.

The firmware's own driver runs in a greenlet against the RTL through
cocotbext-axi's AXI4-Lite manager, in lockstep with the golden model as scoreboard
(:class:`tests.support.lockstep.Lockstep`). Run from pytest: ``cocotb_tests/test_cocotb.py``.
"""

import itertools
import logging
import os
import random

import cocotb
from cocotb.triggers import ClockCycles, ReadOnly, RisingEdge

from hdl.contract.model import ArmDecoderModel, OKAY, SLVERR
from hdl.contract.params import LearningParams
from hdl.contract.regmap import OFF_ACTIVE, register_map
from tests.support.decoder_cases import DIRECTED, cluster_stream, random_stream
from firmware.driver import ArmDecoderDriver, Neuron
from tests.support.lockstep import EVENTS, Lockstep
from sim.cosim.runner import params_from_env
from sim.cosim.testbench import BlockingBus, DecoderTestbench, run_sync

PARAMS = params_from_env()
STEPS = int(os.environ.get("MBA_RANDOM_STEPS", "300"))
log = logging.getLogger("cocotb.tb_decoder")


def _make(tb, learning=None):
    ls = Lockstep.with_model(PARAMS, {"rtl": BlockingBus(tb)}, learning=learning)
    ls.configure(learning or LearningParams())
    return ls


def report(name, ls):
    log.info("%s: %d decodes; events %s", name, ls.steps,
             ", ".join(f"{k} {v}" for k, v in ls.events.items()))


@cocotb.test()
async def test_directed_cases(dut):
    """Every directed case of tests.support.decoder_cases, each after a reset."""
    tb = DecoderTestbench(dut)
    await tb.start()
    for name, case in DIRECTED.items():
        await tb.reset()

        def run(case=case):
            ls = _make(tb)
            case(ls)
            return ls

        ls = await run_sync(run)
        report(name, ls)


@cocotb.test()
async def test_random_streams(dut):
    """Seeded constrained-random streams: random learning constants, clusters + noise."""
    tb = DecoderTestbench(dut)
    await tb.start()
    seed = cocotb.RANDOM_SEED
    total = dict.fromkeys(EVENTS, 0)
    for k in range(3):
        await tb.reset()

        def run(k=k):
            ls = _make(tb)
            random_stream(ls, random.Random(seed * 31 + k), STEPS)
            return ls

        ls = await run_sync(run)
        report(f"random stream {k} (seed {seed})", ls)
        for e, v in ls.events.items():
            total[e] += v
    log.info("event totals: %s", total)
    for e in ("created", "updated", "several_active"):
        assert total[e], f"no decode hit {e!r}"


@cocotb.test()
async def test_idle_and_backpressure(dut):
    """The AXI4-Lite protocol with pauses on every channel, manager and slave side."""
    tb = DecoderTestbench(dut)
    await tb.start()
    wi, ri = tb.axi.write_if, tb.axi.read_if
    patterns = [[1, 1, 0], [0, 1], [1, 0, 0, 1, 1], [0, 0, 1]]
    for ch, pat in zip((wi.aw_channel, wi.w_channel, wi.b_channel), patterns):
        ch.set_pause_generator(itertools.cycle(pat))
    for ch, pat in zip((ri.ar_channel, ri.r_channel), patterns[1:]):
        ch.set_pause_generator(itertools.cycle(pat))

    def run():
        ls = _make(tb)
        random_stream(ls, random.Random(5), max(40, STEPS // 4))
        return ls

    report("back-pressure", await run_sync(run))


@cocotb.test()
async def test_unmapped_and_readonly_accesses(dut):
    """SLVERR for unmapped, read-only and partial writes; nothing changes."""
    tb = DecoderTestbench(dut)
    await tb.start()
    rm = register_map(PARAMS)

    def run():
        ls = _make(tb)
        for x in cluster_stream(PARAMS, random.Random(2), 10):
            ls.decode(x)
        before = (ls.registers(), ls.table())
        bad = [0x03C, 0x058, 0x05C, 0x0FC, OFF_ACTIVE + 4 * PARAMS.active_words, 0xFFC]
        bad += [0x060 + 4 * PARAMS.dims] if PARAMS.dims < 8 else []
        for d in ls.drivers.values():
            for addr in bad:
                assert d.bus.read(addr)[1] == SLVERR, hex(addr)
                assert d.bus.write(addr, 0xFFFFFFFF) == SLVERR, hex(addr)
            for name in ("ID", "STATUS", "CYCLES", "ACTIVE0", "DECODES"):
                assert d.bus.write(rm.addr(name), 0) == SLVERR, name
            assert d.bus.write(rm.addr("TABLE_INDEX"), PARAMS.neurons) == SLVERR
            assert d.bus.write(rm.addr("T_MIN"), 5, strb=0b0011) == SLVERR
        assert (ls.registers(), ls.table()) == before
        return ls

    await run_sync(run)


@cocotb.test()
async def test_reset_during_a_decode(dut):
    """Reset in the middle of a decode: the decoder comes back clean."""
    tb = DecoderTestbench(dut)
    await tb.start()
    rm = register_map(PARAMS)

    def train():
        d = ArmDecoderDriver(BlockingBus(tb), PARAMS)
        d.configure(LearningParams(t_ini=0.3))
        for x in cluster_stream(PARAMS, random.Random(8), 20):
            d.decode(x)
        # The last neuron in use (T = 0: never active), so that a decode scans it all.
        table = d.read_table()
        table[-1] = Neuron(True, 0, 1, [0] * PARAMS.dims)
        d.write_table(table)

    await run_sync(train)
    # Start a decode by hand and reset it half way.
    assert await tb.write_resp(rm.addr("CTRL"), 1) == OKAY
    assert dut.busy.value == 1
    await ClockCycles(dut.clk, max(1, PARAMS.depth // 2))
    assert dut.busy.value == 1
    await tb.reset()

    def check():
        ls = Lockstep(PARAMS, {"model": ArmDecoderModel(PARAMS), "rtl": BlockingBus(tb)})
        assert all(not n.valid and n.t == 0 and n.pr == 0 for n in ls.table())
        assert ls.read("DECODES") == (0, OKAY)
        assert ls.read("STATUS") == (0, OKAY)
        ls.registers()
        ls.configure(LearningParams())
        for x in cluster_stream(PARAMS, random.Random(9), 30):
            ls.decode(x)
        ls.table()
        return ls

    report("after reset", await run_sync(check))


@cocotb.test()
async def test_irq_follows_done(dut):
    """irq rises at the end of each decode and falls at the next start."""
    tb = DecoderTestbench(dut)
    await tb.start()
    rm = register_map(PARAMS)
    ctrl = rm["CTRL"].pack(IRQ_EN=1, AUTOSTART=1)
    assert await tb.write_resp(rm.addr("CTRL"), ctrl) == OKAY
    assert dut.irq.value == 0
    last_input = rm.addr(f"INPUT{PARAMS.input_words - 1}")
    for k in range(3):
        assert await tb.write_resp(last_input, 17 * k) == OKAY
        assert dut.irq.value == 0
        await RisingEdge(dut.irq)
        await ReadOnly()        # busy settles in the same time step, maybe later
        assert dut.busy.value == 0
