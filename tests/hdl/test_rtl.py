"""The RTL against the golden model, register write for register write, in Amaranth's
simulator: directed cases, parameter edges and seeded random streams, for several
decoder shapes (L = 1 and L > 1)."""

import random
import zlib

import pytest

from hdl.contract.model import ArmDecoderModel, OKAY, SLVERR, clear_cycles, decode_cycles
from hdl.contract.params import PR_ONE, REQUEST_CYCLES, DecoderParams, LearningParams
from hdl.contract.regmap import register_map
from firmware.driver import ArmDecoderDriver, Neuron
from hdl.formal.decoder import busy_bound
from sim.cosim.amaranth_backend import AmaranthBus
from tests.support.decoder_cases import DIRECTED, cluster_stream, random_stream
from tests.support.lockstep import Lockstep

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


#: Run with ``-m slow`` only (the cocotb suites run an eight-lane and a four-lane shape
#: in ``make test``).
SLOW_SHAPES = {"N64-n2-W8-L8", "N32-n3-W6-L4"}


@pytest.fixture(params=[pytest.param(k, marks=pytest.mark.slow) if k in SLOW_SHAPES else k
                        for k in SHAPES], scope="module")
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
    rng = random.Random(zlib.crc32(f"{reg}={value}".encode()))   # the same in every process
    raws = [[-32768, 32767], [32767, -32768], [0, 0], [255, 255]]
    stream = raws + list(cluster_stream(params, rng, 40))
    for x in stream:
        ls.decode(x)
    ls.table()


#: N 64: a decode long enough for any refused write, and half the table reads of N 128.
BUSY_PARAMS = DecoderParams(neurons=64, dims=2, lanes=1)


def _state(bus, params):
    """Every register and the neuron table."""
    rm = register_map(params)
    regs = {r.name: bus.read(r.offset) for r in rm}
    return regs, ArmDecoderDriver(bus, params).read_table()


def _busy_writes():
    """(label, register, value): every writable register, and CTRL's START and CLEAR."""
    out = [("CTRL.START", "CTRL", 0b0001), ("CTRL.CLEAR", "CTRL", 0b0010),
           ("CTRL.IRQ_EN", "CTRL", 0b1000)]
    for r in register_map(BUSY_PARAMS):
        if r.access == "rw" and r.kind != "CTRL":
            value = 1 if r.kind == "TABLE_INDEX" else 0x5A5A5A5A
            out.append((r.name, r.name, value))
    return out


@pytest.mark.parametrize("label,name,value", _busy_writes(), ids=lambda v: str(v))
def test_a_write_while_busy_gets_slverr_and_changes_nothing(label, name, value):
    """docs/arm-decoder.md: while STATUS.BUSY every write is an error and changes nothing.
    The golden model is never busy, so the check is against the model's state after the
    same decode without the refused write. INPUT writes run with AUTOSTART on: the last
    word would start a decode."""
    params = BUSY_PARAMS
    rm = register_map(params)
    rtl, model = AmaranthBus(params), ArmDecoderModel(params)
    for bus in (rtl, model):
        d = ArmDecoderDriver(bus, params)
        d.configure(LearningParams(), ranges=[(0, 255)] * params.dims, autostart=False)
        # A neuron in use at the top of the memory: the decode scans all N words.
        for reg, v in (("TABLE_INDEX", params.neurons - 1), ("TABLE_VALID", 1),
                       ("TABLE_T", 9), ("TABLE_CTRL", 1), ("TABLE_INDEX", 3),
                       ("INPUT0", 40 | (50 << 16))):
            assert bus.write(rm.addr(reg), v) == OKAY
        # START, with AUTOSTART set for the INPUT case.
        assert bus.write(rm.addr("CTRL"), 0b0101) == OKAY
    assert rtl.read(rm.addr("STATUS"))[0] & 1, "the decode should still be running"
    assert rtl.write(rm.addr(name), value) == SLVERR
    assert rtl.read(rm.addr("STATUS"))[0] & 1, "the refused write took longer than the decode"
    rtl.wait_idle()
    assert _state(rtl, params) == _state(model, params)


def test_bus_transaction_cycles():
    """docs/arm-decoder.md section 9: 4 cycles a transaction, 6 with a shadow load."""
    params = SHAPES["N16-n2-W8-L1"]
    rtl = AmaranthBus(params)
    rm = register_map(params)
    for op, cycles in [(lambda: rtl.read(rm.addr("STATUS")), 4),
                       (lambda: rtl.write(rm.addr("T_MIN"), 5), 4),
                       (lambda: rtl.write(rm.addr("TABLE_INDEX"), 3), 6),
                       (lambda: rtl.write(rm.addr("TABLE_CTRL"), 1), 4),
                       (lambda: rtl.write(rm.addr("TABLE_CTRL"), 2), 6)]:
        before = rtl.cycles
        op()
        assert rtl.cycles - before == cycles


def test_busy_lasts_the_engine_cycles_and_the_request():
    """BUSY's bound (``busy_bound``, proven by ``DecoderProperties``): a decode that scans
    a full table and updates every neuron keeps BUSY high for CYCLES =
    decode_cycles(p, N) and the request's REQUEST_CYCLES before the engine starts; a
    clear for N/L and the same two."""
    p = DecoderParams(neurons=2, dims=1, width=4, lanes=1, centre_frac=0)
    rtl = AmaranthBus(p)
    d = ArmDecoderDriver(rtl, p)
    d.configure(LearningParams(), autostart=False)
    t_max = (1 << p.tw) - 1                     # every neuron covers every S
    d.write_table([Neuron(1, t_max, PR_ONE, (3,)), Neuron(1, t_max, PR_ONE, (9,))])
    assert d.decode([0]).active == (0, 1)
    assert d.read("CYCLES") == decode_cycles(p, p.neurons)
    assert rtl.last_busy == busy_bound(p) == decode_cycles(p, p.neurons) + REQUEST_CYCLES
    d.clear()
    assert rtl.last_busy == clear_cycles(p) + REQUEST_CYCLES


def test_a_design_that_never_becomes_idle_is_an_error_not_a_hang():
    """AmaranthBus waits for the clear after reset with a bound: a broken design (a
    mutant whose engine never ends) fails the test that builds it instead of hanging."""
    from amaranth import Module
    from amaranth.lib import wiring
    from amaranth.lib.wiring import In, Out
    from hdl.rtl.bus import AxiLiteSignature
    from hdl.contract.errors import MbaError

    class Stuck(wiring.Component):
        s_axil: In(AxiLiteSignature(12))
        busy: Out(1)

        def elaborate(self, platform):
            m = Module()
            m.d.comb += self.busy.eq(1)
            return m

    with pytest.raises(MbaError, match="stayed busy for more than"):
        AmaranthBus(DecoderParams(neurons=8, dims=1), dut=Stuck())
