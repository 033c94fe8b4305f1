"""No read-write collision of the neuron table reaches a result: no port of a bank ever
loads the word of an address that either port writes in its read's cycle
(:class:`CollisionProperties` for a decoder, :class:`CoprocessorCollisionProperties`
for the coprocessor and its shared engines), so ``no_rw_check`` on the banks is sound
whatever a block RAM returns on a collision."""

from amaranth import *
from amaranth.hdl import Assert, Assume, Cover
from amaranth.hdl._ast import AnySeq, Initial
from amaranth.lib import wiring

from ..contract.regmap import register_map
from ..rtl.coprocessor import Coprocessor
from ..rtl.decoder import DecoderCore
from .harness import collided_in_decode, ever, free_requester, held_until_ready

__all__ = ["CollisionProperties", "CoprocessorCollisionProperties"]


def _no_collision_loaded(m, probe):
    """Assert, in every cycle from any state, that no bank port's output register loads
    a collided word (``probe`` bit 0, :class:`~hdl.rtl.memory.NeuronMemory`)."""
    m.d.comb += Assert(~probe[0])


class CollisionProperties(wiring.Component):
    """A decoder (:class:`~hdl.rtl.decoder.DecoderCore`, any shape, the default one
    included) behind a free requester, ``start`` free (not during a request, as in the
    coprocessor).

    Asserted: in every cycle, no bank port loads the word of an address that either
    port writes in that cycle (it loads zero instead, the output reset). With
    ``covers``: such a read zeroed during a decode (the first after the clear that
    follows reset) and then a read of STATUS that shows it ended; one while idle after
    a table commit, then a read; so collisions do happen and the gate is not idle.
    """

    def __init__(self, params, *, covers=False):
        self.params = params
        self.covers = covers
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        probe = Signal(2)
        m.submodules.dut = dut = DecoderCore(self.params, collision_probe=probe)
        rst = ResetSignal()
        m.d.comb += Assume(rst == Initial())
        req, _ = free_requester(m, dut.bus.ack)
        m.d.comb += [getattr(dut.bus, n).eq(v) for n, v in req.items()]
        start = AnySeq(1)
        m.d.comb += [dut.start.eq(start), Assume(~(start & dut.bus.valid))]
        _no_collision_loaded(m, probe)
        if self.covers:
            rm = register_map(self.params)
            status = rm["STATUS"]
            zeroed = probe[1]
            in_decode = collided_in_decode(m, zeroed, dut.busy)
            read = ~rst & dut.bus.ack & ~dut.bus.write & ~dut.bus.err
            ended = (read & (dut.bus.addr == status.offset)
                     & dut.bus.rdata[status.field("DONE").lsb])
            table_ctrl = rm["TABLE_CTRL"].offset
            committed = ever(m, ~rst & dut.bus.ack & dut.bus.write & ~dut.bus.err
                             & (dut.bus.addr == table_ctrl), "committed")
            idle = ever(m, ~rst & zeroed & ~dut.busy & committed, "idle")
            m.d.comb += [Cover(in_decode & ended), Cover(idle & read)]
        return m


class CoprocessorCollisionProperties(wiring.Component):
    """:class:`CollisionProperties` for the coprocessor (``decoders``: its shapes, the
    default five when omitted), whose decoders of one shape share an engine and read
    the table through the gated port (:class:`~hdl.rtl.memory.NeuronMemory`
    ``read_gate``), behind a free AXI4-Lite manager (each VALID held with its payload
    until READY).

    Asserted: in every cycle, no bank port of any decoder loads a collided word. With
    ``covers``: a read zeroed while a decoder is busy after the clear, then a read
    response.
    """

    def __init__(self, decoders=None, *, covers=False):
        self.decoders = decoders
        self.covers = covers
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        probe = Signal(2)
        m.submodules.dut = dut = Coprocessor(decoders=self.decoders, collision_probe=probe)
        m.d.comb += Assume(ResetSignal() == Initial())
        for _, member, value in dut.s_axil.signature.flatten(dut.s_axil):
            if member.flow == wiring.In:        # the manager's: free
                m.d.comb += value.eq(AnySeq(Shape.cast(value.shape())))
        axi = dut.s_axil
        for waiting, steady in (
                held_until_ready(m, axi.awvalid, axi.awready, [axi.awaddr], "aw"),
                held_until_ready(m, axi.wvalid, axi.wready, [axi.wdata, axi.wstrb], "w"),
                held_until_ready(m, axi.arvalid, axi.arready, [axi.araddr], "ar")):
            with m.If(~ResetSignal() & waiting):
                m.d.comb += Assume(steady)
        _no_collision_loaded(m, probe)
        if self.covers:
            in_decode = collided_in_decode(m, probe[1], dut.busy)
            m.d.comb += Cover(in_decode & axi.rvalid & axi.rready & ~dut.busy)
        return m
