"""The RTL against the golden model, register write for register write, in Amaranth's
simulator: directed cases, parameter edges and seeded random streams, for several
decoder shapes (L = 1 and L > 1)."""

import random

import pytest

from hdl.contract.model import ArmDecoderModel, OKAY, SLVERR
from hdl.contract.params import DecoderParams, LearningParams
from hdl.contract.regmap import OFF_ACTIVE, register_map
from firmware.driver import ArmDecoderDriver
from hdl.sim_backend import AmaranthBus
from sim.cosim.decoder_cases import DIRECTED, cluster_stream, random_stream
from sim.cosim.lockstep import Lockstep

SHAPES = {
    "N16-n2-W8-L1": DecoderParams(neurons=16, dims=2, width=8, lanes=1, centre_frac=8),
    "N32-n3-W6-L4": DecoderParams(neurons=32, dims=3, width=6, lanes=4, centre_frac=4),
    "N8-n1-W12-L2": DecoderParams(neurons=8, dims=1, width=12, lanes=2, centre_frac=0),
    "N64-n2-W8-L8": DecoderParams(neurons=64, dims=2, width=8, lanes=8, centre_frac=8),
}


def make(params, learning=None):
    ls = Lockstep.with_model(params, {"rtl": AmaranthBus(params, learning=learning)},
                             learning=learning)
    ls.configure(learning or LearningParams())
    return ls


@pytest.fixture(params=list(SHAPES), scope="module")
def shape(request):
    return SHAPES[request.param]


@pytest.mark.parametrize("case", list(DIRECTED))
def test_directed(shape, case):
    DIRECTED[case](make(shape))


def test_reset_restores_the_reset_state(shape):
    params = shape
    rtl = AmaranthBus(params)
    model = ArmDecoderModel(params)
    rng = random.Random(7)
    for bus in (rtl, model):
        d = ArmDecoderDriver(bus, params)
        d.configure(LearningParams(t_ini=0.3, seed=99))
        for x in cluster_stream(params, random.Random(3), 10):
            d.decode(x)
    rtl.reset()
    model.reset()
    ls = Lockstep(params, {"model": model, "rtl": rtl})
    assert all(not n.valid and n.t == 0 for n in ls.table())
    regs = ls.registers()
    assert regs == ArmDecoderDriver(ArmDecoderModel(params), params).registers()
    assert ls.read("DECODES") == (0, OKAY)
    ls.configure(LearningParams())
    for x in cluster_stream(params, rng, 20):
        ls.decode(x)


@pytest.mark.parametrize("seed", [1, 2])
def test_random_stream(shape, seed):
    ls = make(shape)
    random_stream(ls, random.Random(seed * 1000 + shape.neurons), 120)
    assert ls.events["created"] and ls.events["updated"]


EDGES = [
    ("RATES", 0x000000), ("RATES", 0x070707), ("RATES", 0x070007), ("RATES", 0x0F0F0F),
    ("T_MIN", 0), ("T_MIN", -1), ("T_INI", 0), ("T_INI", -1),
    ("PR_MIN", 0), ("PR_MIN", 0xFFFF), ("PRUNE_AT", 0), ("PRUNE_AT", 0xFFFF),
    ("LFSR", 0), ("LFSR", 0xFFFF),
    ("NORM_SCALE0", 0), ("NORM_SCALE0", (1 << 17) - 1), ("NORM_OFFSET0", 0x8000),
    ("NORM_OFFSET0", 0x7FFF),
]


@pytest.mark.parametrize("reg,value", EDGES)
def test_parameter_edges(reg, value):
    params = SHAPES["N16-n2-W8-L1"]
    ls = make(params, LearningParams(t_ini=0.5, t_min=0.2, pr_min=0.99))
    assert ls.write(reg, value & 0xFFFFFFFF) == OKAY
    rng = random.Random(hash((reg, value)) & 0xFFFF)
    raws = [[-32768, 32767], [32767, -32768], [0, 0], [255, 255]]
    stream = raws + list(cluster_stream(params, rng, 40))
    for x in stream:
        ls.decode(x)
    ls.table()


def test_bus_errors_change_nothing():
    params = SHAPES["N16-n2-W8-L1"]
    ls = make(params)
    ls.decode([10, 20])
    before = (ls.registers(), ls.table())
    rm = register_map(params)
    for addr in (0x03C, 0x058, 0x0FC, OFF_ACTIVE + 4 * params.active_words, 0xFFC):
        for d in ls.drivers.values():
            assert d.bus.read(addr)[1] == SLVERR
            assert d.bus.write(addr, 0xFFFFFFFF) == SLVERR
    for name in ("ID", "STATUS", "CYCLES", "ACTIVE0"):
        for d in ls.drivers.values():
            assert d.bus.write(rm.addr(name), 0) == SLVERR
    for d in ls.drivers.values():
        assert d.bus.write(rm.addr("TABLE_INDEX"), params.neurons) == SLVERR
        assert d.bus.write(rm.addr("T_MIN"), 5, strb=0b0011) == SLVERR
    assert (ls.registers(), ls.table()) == before


def test_writes_while_busy_are_refused():
    params = SHAPES["N64-n2-W8-L8"]
    rtl = AmaranthBus(params)
    rm = register_map(params)
    t_min = rtl.read(rm.addr("T_MIN"))[0]
    # A neuron in use at the top of the memory: the decode scans every word.
    assert rtl.write(rm.addr("TABLE_INDEX"), params.neurons - 1) == OKAY
    assert rtl.write(rm.addr("TABLE_VALID"), 1) == OKAY
    assert rtl.write(rm.addr("TABLE_CTRL"), 1) == OKAY
    assert rtl.write(rm.addr("CTRL"), 1) == OKAY
    assert rtl.read(rm.addr("STATUS"))[0] & 1       # BUSY
    assert rtl.write(rm.addr("T_MIN"), 7) == SLVERR
    rtl.wait_idle()
    assert rtl.read(rm.addr("T_MIN"))[0] == t_min
    assert rtl.read(rm.addr("STATUS"))[0] & 2       # DONE


def test_bus_transaction_cycles():
    """docs/arm-decoder.md section 9: 4 cycles a transaction, 5 with a shadow load."""
    params = SHAPES["N16-n2-W8-L1"]
    rtl = AmaranthBus(params)
    rm = register_map(params)
    for op, cycles in [(lambda: rtl.read(rm.addr("STATUS")), 4),
                       (lambda: rtl.write(rm.addr("T_MIN"), 5), 4),
                       (lambda: rtl.write(rm.addr("TABLE_INDEX"), 3), 5),
                       (lambda: rtl.write(rm.addr("TABLE_CTRL"), 1), 4),
                       (lambda: rtl.write(rm.addr("TABLE_CTRL"), 2), 5)]:
        before = rtl.cycles
        op()
        assert rtl.cycles - before == cycles
