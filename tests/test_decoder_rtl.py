"""The RTL against the golden model, register write for register write, in Amaranth's
simulator: directed cases, parameter edges and seeded random streams, for several
decoder shapes (L = 1 and L > 1)."""

import random

import pytest

from mba.decoder.model import ArmDecoderModel, OKAY, SLVERR, decode_cycles
from mba.decoder.params import PR_ONE, DecoderParams, LearningParams
from mba.decoder.regmap import OFF_ACTIVE, register_map
from mba.firmware.driver import ArmDecoderDriver, Neuron
from mba.hdl.sim_backend import AmaranthBus
from mba.lockstep import Lockstep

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


def top(params):
    return (1 << params.width) - 1


def cluster_stream(params, rng, steps, centres=4, spread=0.03):
    """Inputs around a few random centres, plus a few uniform ones."""
    hi = top(params)
    cs = [[rng.uniform(0.1, 0.9) for _ in range(params.dims)] for _ in range(centres)]
    for _ in range(steps):
        if rng.random() < 0.1:
            yield [rng.randrange(0, hi + 1) for _ in range(params.dims)]
        else:
            c = rng.choice(cs)
            yield [min(hi, max(0, round((x + rng.gauss(0, spread)) * hi))) for x in c]


@pytest.fixture(params=list(SHAPES), scope="module")
def shape(request):
    return SHAPES[request.param]


def test_first_input_creates_neuron_zero(shape):
    ls = make(shape)
    x = [top(shape) // 3] * shape.dims
    r, cycles = ls.decode(x)
    assert r.created == 0 and r.active == (0,) and r.pruned is None and not r.full
    assert cycles == shape.neurons // shape.lanes + 3 == decode_cycles(shape, 0)
    t_ini = LearningParams().registers(shape)["T_INI"]
    assert ls.table()[0] == Neuron(True, t_ini, PR_ONE, [x[0] << shape.centre_frac] * shape.dims)


def test_input_inside_one_region_moves_its_centre(shape):
    ls = make(shape)
    fc, cw = shape.centre_frac, shape.cw
    a = [top(shape) // 2] * shape.dims
    ls.decode(a)
    b = [a[0] + 1] + a[1:]
    r, cycles = ls.decode(b)
    assert r.active == (0,) and r.created is None
    assert cycles == decode_cycles(shape, 1)
    # Eq. (1) by hand: alpha = 1/2, T = T_ini.
    t = LearningParams().registers(shape)["T_INI"]
    c0 = a[0] << fc
    expect = c0 + ((t * ((b[0] << fc) - c0)) >> (cw + 1))
    neuron = ls.table()[0]
    assert neuron.c[0] == expect
    regs = LearningParams().registers(shape)
    assert neuron.t == t - ((t - regs["T_MIN"]) >> regs["GAMMA_SHIFT"])


def test_two_overlapping_regions_prune_one(shape):
    ls = make(shape)
    mid = (top(shape) // 2) << shape.centre_frac
    big = min((1 << shape.tw) - 1, 1 << shape.cw)
    table = [Neuron(False, 0, 0, [0] * shape.dims)] * shape.neurons
    table[1] = Neuron(True, big, 62000, [mid] * shape.dims)
    table[shape.neurons - 1] = Neuron(True, big, 61000, [mid] * shape.dims)
    ls.write_table(table)
    ls.write("LFSR", 0x9001)      # next state 0xFC00 > 61000: the candidate goes
    r, cycles = ls.decode([top(shape) // 2] * shape.dims)
    assert r.pruned == shape.neurons - 1          # the lower Pr
    assert r.active == (1,)
    assert cycles == decode_cycles(shape, 2)
    t = ls.table()
    assert t[shape.neurons - 1] == Neuron(False, 0, 0, [0] * shape.dims)
    assert 58982 < t[1].pr < 62000                # step 5's decay toward Pr_min


def test_several_active_without_pruning_when_usage_is_low(shape):
    ls = make(shape)
    mid = (top(shape) // 2) << shape.centre_frac
    big = min((1 << shape.tw) - 1, 1 << shape.cw)
    table = [Neuron(False, 0, 0, [0] * shape.dims)] * shape.neurons
    for j in (0, 1, 2):
        table[j] = Neuron(True, big, 1000, [mid] * shape.dims)
    ls.write_table(table)
    ls.write("PRUNE_AT", 4)                       # three in use: no pruning
    lfsr = ls.read("LFSR")
    r, _ = ls.decode([top(shape) // 2] * shape.dims)
    assert r.active == (0, 1, 2) and r.pruned is None
    assert ls.read("LFSR") == lfsr                # rnd() was not drawn


def test_memory_full_gives_s_to_the_nearest(shape):
    ls = make(shape)
    # Every neuron in use with a tiny region, centres spread over dimension 0.
    table = []
    for j in range(shape.neurons):
        c = [(j * ((1 << shape.cw) - 1)) // (shape.neurons - 1)] + [0] * (shape.dims - 1)
        table.append(Neuron(True, 1, PR_ONE, c))
    ls.write_table(table)
    x = [top(shape)] + [0] * (shape.dims - 1)
    x[0] = (top(shape) * 2) // 3
    r, cycles = ls.decode(x)
    assert r.full and r.created is None and len(r.active) == 1
    assert cycles == decode_cycles(shape, 1)
    assert ls.read("STATUS")[0] & 0x10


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


def test_clear_empties_the_table(shape):
    ls = make(shape)
    for x in cluster_stream(shape, random.Random(4), 15):
        ls.decode(x)
    ls.clear()
    assert all(not n.valid for n in ls.table())
    r, _ = ls.decode([1] * shape.dims)
    assert r.created == 0


@pytest.mark.parametrize("seed", [1, 2])
def test_random_stream(shape, seed):
    rng = random.Random(seed * 1000 + shape.neurons)
    learning = LearningParams(t_ini=rng.choice([0.1, 0.15, 0.3]), t_min=rng.choice([0.02, 0.05]),
                              pr_min=rng.choice([0.5, 0.9]), alpha=rng.choice([1, 0.5, 0.125]),
                              gamma=rng.choice([0.5, 1 / 64]), eta=rng.choice([0.25, 1 / 128]),
                              seed=rng.randrange(1, 65536))
    ls = make(shape, learning)
    for x in cluster_stream(shape, rng, 120, centres=rng.choice([3, 6, 12])):
        ls.decode(x)
    ls.table()
    ev = ls.events
    assert ev["created"] and ev["updated"]


EDGES = [
    ("RATES", 0x000000), ("RATES", 0x0F0F0F), ("RATES", 0x0F000F),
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
    assert rtl.write(rm.addr("CTRL"), 1) == OKAY
    assert rtl.read(rm.addr("STATUS"))[0] & 1       # BUSY
    assert rtl.write(rm.addr("T_MIN"), 7) == SLVERR
    rtl.wait_idle()
    assert rtl.read(rm.addr("T_MIN"))[0] == t_min
    assert rtl.read(rm.addr("STATUS"))[0] & 2       # DONE
