"""The coprocessor: several ARM decoders (one per behaviour module) behind one
AXI4-Lite slave port, as the paper put them beside a MicroBlaze (Sec. VI).

Address map (16-bit byte address, 64 KiB):

=================  ===========================================================
``k * 0x1000``     decoder k's 4 KiB register window, exactly as a stand-alone
                   decoder's (``docs/arm-decoder.md``), k = 0 .. K-1
``0xF000``         the global window (:data:`GLOBAL_REGISTERS`)
anything else      unmapped: SLVERR, nothing changes
=================  ===========================================================

What the decoders share: the AXI4-Lite slave (one transaction in flight for the
whole coprocessor, 4 cycles as for one decoder), the internal register bus with
its address and write data, and therefore the address-decoding logic of decoders
of the same shape (synthesis merges identical logic).

With ``shared_engine=True`` (the default) the decoders of one shape (equal
``DecoderParams``) also share one decode engine (:class:`~.decode_engine.DecodeEngine`:
control unit, normaliser, neuron unit, the n multipliers) through an
:class:`~.engine_selector.EngineSelector`; each keeps its state
(:class:`~.decoder_state.DecoderState`: registers, neuron memory, LFSR, T_INI,
DECODES, results, ACTIVE). The firmware decodes the modules one after another, so
one engine per shape is enough. Serialisation: a decoder started while its engine is
busy waits, BUSY from its start to its DONE; when the engine frees, the lowest-numbered
waiting decoder goes next. CYCLES counts the engine's cycles of the decoder's own
decode (``docs/arm-decoder.md``, section 9), not the wait; nothing else a decoder
shows changes. A shape held by one decoder only gets an engine of its own.

With ``shared_engine=False`` each decoder has its own engine and all of them can
decode at the same time.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.params import DecoderParams, LearningParams
from ..contract.regmap import COPRO_ID, GLOBAL_BASE, GLOBAL_REGISTERS, WINDOW_BYTES
from ..contract.errors import MbaError
from .bus import AxiLiteSignature, AxiLiteSlave
from .decode_engine import DecodeEngine
from .decoder import ADDR_WIDTH as DECODER_ADDR_WIDTH, DecoderCore
from .decoder_state import DecoderState
from .engine_selector import EngineSelector

__all__ = ["Coprocessor", "COPRO_ADDR_WIDTH", "GLOBAL_BASE", "GLOBAL_REGISTERS", "COPRO_ID",
           "MAX_DECODERS", "DEFAULT_DECODERS", "decoder_base"]

#: Byte-address bits of the coprocessor's port.
COPRO_ADDR_WIDTH = 16
#: At most this many decoders (the windows below the global one).
MAX_DECODERS = GLOBAL_BASE // WINDOW_BYTES
#: Decoders of the default coprocessor: the paper's five behaviour modules.
DEFAULT_DECODERS = 5


def decoder_base(k):
    """Byte address of decoder ``k``'s window."""
    return k * WINDOW_BYTES


class Coprocessor(wiring.Component):
    """K ARM decoders behind one AXI4-Lite slave.

    Parameters
    ----------
    decoders : sequence of DecoderParams, optional
        One entry per decoder (1 to 15); five default decoders when omitted.
    learning : LearningParams or sequence of LearningParams, optional
        Reset values of the learning registers, for all decoders or one per decoder.
    collision_probe : Signal(2), optional
        Formal harnesses only (:class:`~.memory.NeuronMemory`): every decoder's.
    shared_engine : bool
        One decode engine per shape, shared by the decoders of that shape (default),
        or one engine per decoder (``False``).

    Attributes
    ----------
    s_axil : In(AxiLiteSignature(16))
    irq : Out(1)
        OR of the decoders' irq lines.
    irqs : Out(K)
        Decoder k's irq line in bit k.
    busy : Out(1)
        Some decoder is busy.
    """

    def __init__(self, *, decoders=None, learning=None, shared_engine=True,
                 collision_probe=None):
        if not isinstance(shared_engine, bool):
            raise TypeError(f"shared_engine must be True or False, not {shared_engine!r}")
        if decoders is None:
            decoders = [DecoderParams()] * DEFAULT_DECODERS
        if isinstance(decoders, DecoderParams) or not hasattr(decoders, "__len__"):
            raise TypeError(f"decoders must be a sequence of DecoderParams, not {decoders!r}")
        decoders = tuple(decoders)
        for p in decoders:
            if not isinstance(p, DecoderParams):
                raise TypeError(f"decoders must hold DecoderParams, not {p!r}")
        if not 1 <= len(decoders) <= MAX_DECODERS:
            raise MbaError(f"a coprocessor holds 1 to {MAX_DECODERS} decoders, not {len(decoders)}")
        if learning is None or isinstance(learning, LearningParams):
            learning = (learning or LearningParams(),) * len(decoders)
        learning = tuple(learning)
        if (len(learning) != len(decoders)
                or not all(isinstance(x, LearningParams) for x in learning)):
            raise TypeError("learning must be a LearningParams or one per decoder")
        self.decoders = decoders
        self.learning = learning
        self.shared_engine = shared_engine
        self.collision_probe = collision_probe
        #: Decoder indices per engine: one group per shape when shared, else one each.
        groups = {}
        for k, p in enumerate(decoders):
            groups.setdefault(p if shared_engine else k, []).append(k)
        self.engine_groups = tuple(tuple(g) for g in groups.values())
        super().__init__({
            "s_axil": In(AxiLiteSignature(COPRO_ADDR_WIDTH)),
            "irq": Out(1),
            "irqs": Out(len(decoders)),
            "busy": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        K = len(self.decoders)
        # formal harnesses only: one collision probe per decoder, ORed into ours
        probes = [Signal(2, name=f"decoder{k}_collision") if self.collision_probe is not None
                  else None for k in range(K)]
        m.submodules.axi = axi = AxiLiteSlave(addr_width=COPRO_ADDR_WIDTH)
        wiring.connect(m, wiring.flipped(self.s_axil), axi.axi)
        bus = axi.reg
        target = bus.addr[DECODER_ADDR_WIDTH:]     # which 4 KiB window

        cores = [None] * K
        for g, group in enumerate(self.engine_groups):
            p = self.decoders[group[0]]
            if len(group) == 1:
                k, = group
                cores[k] = m.submodules[f"decoder{k}"] = DecoderCore(
                    p, learning=self.learning[k], collision_probe=probes[k])
                continue
            m.submodules[f"engine{g}"] = engine = DecodeEngine(p)
            m.submodules[f"selector{g}"] = selector = EngineSelector(p, count=len(group))
            wiring.connect(m, engine.port, selector.engine)
            m.d.comb += [engine.start.eq(selector.start), engine.clear.eq(selector.clear)]
            for j, k in enumerate(group):
                cores[k] = state = DecoderState(p, learning=self.learning[k], shared=True,
                                                collision_probe=probes[k])
                m.submodules[f"decoder{k}"] = state
                wiring.connect(m, selector.decoders[j], state.engine)
                m.d.comb += [
                    selector.req_start[j].eq(state.req_start),
                    selector.req_clear[j].eq(state.req_clear),
                    state.grant.eq(selector.grant[j]),
                    state.sel.eq(selector.sel[j]),
                ]
        for k, core in enumerate(cores):
            m.d.comb += [
                core.bus.valid.eq(bus.valid & (target == k)),
                core.bus.write.eq(bus.write),
                core.bus.addr.eq(bus.addr[:DECODER_ADDR_WIDTH]),
                core.bus.wdata.eq(bus.wdata),
                core.bus.wstrb.eq(bus.wstrb),
            ]
        irqs = Cat(c.irq for c in cores)
        busys = Cat(c.busy for c in cores)
        m.d.comb += [self.irqs.eq(irqs), self.irq.eq(irqs.any()), self.busy.eq(busys.any())]

        # The global window and the unmapped windows: acknowledged one cycle after the
        # request, like a decoder's register; rdata and err are zero otherwise.
        g_ack = Signal()
        g_rdata = Signal(32)
        g_err = Signal()
        offset = bus.addr[:DECODER_ADDR_WIDTH]
        is_global = target == (GLOBAL_BASE >> DECODER_ADDR_WIDTH)
        mine = Signal()
        m.d.comb += mine.eq(bus.valid & (target >= K) & ~g_ack)
        start_sel = bus.wdata[:K]
        # START reaches the decoders from a register (in the acknowledge cycle, as a
        # decoder's own CTRL.START): the global window's decoding stays off their
        # request logic.
        start_q = Signal(K)
        m.d.sync += start_q.eq(0)
        m.d.comb += [c.start.eq(start_q[k]) for k, c in enumerate(cores)]
        with m.If(g_ack):
            m.d.sync += [g_ack.eq(0), g_rdata.eq(0), g_err.eq(0)]
        with m.Elif(mine):
            m.d.sync += [g_ack.eq(1), g_err.eq(1)]
            with m.If(is_global):
                with m.If(~bus.write):
                    with m.Switch(offset):
                        with m.Case(0x000):
                            m.d.sync += [g_rdata.eq(COPRO_ID), g_err.eq(0)]
                        with m.Case(0x004):
                            m.d.sync += [g_rdata.eq(K | (DECODER_ADDR_WIDTH << 8)), g_err.eq(0)]
                        with m.Case(0x008):
                            m.d.sync += g_err.eq(0)
                        with m.Case(0x00C):
                            m.d.sync += [g_rdata.eq(Cat(irqs, C(0, 16 - K), busys)),
                                         g_err.eq(0)]
                with m.Elif((offset == 0x008) & (bus.wstrb == 0b1111)
                            & ~(start_sel & busys).any()):
                    m.d.sync += [g_err.eq(0), start_q.eq(start_sel)]

        m.d.comb += [
            bus.ack.eq(g_ack | Cat(c.bus.ack for c in cores).any()),
            bus.err.eq(g_err | Cat(c.bus.err for c in cores).any()),
        ]
        rdata = g_rdata
        for c in cores:
            rdata = rdata | c.bus.rdata
        m.d.comb += bus.rdata.eq(rdata)
        if self.collision_probe is not None:
            m.d.comb += self.collision_probe.eq(
                Cat(Cat(q[i] for q in probes).any() for i in range(2)))
        return m
