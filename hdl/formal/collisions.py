"""The neuron table's read-write collisions never reach a result: two copies side by
side, the second's reads after a collision arbitrary (:class:`CollisionProperties`,
:class:`CoprocessorCollisionProperties`)."""

from amaranth import *
from amaranth.hdl import Assert, Assume, Cover
from amaranth.hdl._ast import AnySeq, Initial
from amaranth.lib import wiring

from ..contract.regmap import register_map
from ..rtl.coprocessor import Coprocessor
from ..rtl.decoder import DecoderCore
from .harness import collided_in_decode, ever, free_requester, held_until_ready

__all__ = ["CollisionProperties", "CoprocessorCollisionProperties"]


class CollisionProperties(wiring.Component):
    """The neuron table's read-write collisions never matter, so ``no_rw_check`` on its
    banks (:mod:`~.memory`) is sound: two decoders (:class:`~.decoder.DecoderCore`, a
    small shape) side by side, driven alike by one free requester and one free
    ``start`` (not during a request); in the second, every read that follows a
    collision (its address written by either port in the read's cycle) returns an
    arbitrary value, chosen anew by the solver each time.

    Asserted: after reset, at every cycle the two answer the bus alike (ack, data,
    err) and agree on BUSY and irq. So whatever a block RAM returns on a collision
    (old data, new data, garbage), no register, result or table word a firmware can
    read differs.

    Covered: an arbitrary read value during a decode (the first after the clear that
    follows reset), then a read of STATUS after it ended; one while idle after a table
    commit, then a read; so that collisions do happen within the depth and the
    property is not vacuous. With ``deep_covers``, also one in a decode that updated a
    neuron (the second decode: depth 34 with boolector, ``docs/verification.md``).
    """

    def __init__(self, params, *, deep_covers=False):
        self.params = params
        self.deep_covers = deep_covers
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        probe = Signal()
        m.submodules.a = a = DecoderCore(self.params)
        m.submodules.b = b = DecoderCore(self.params, collision_probe=probe)
        rst = ResetSignal()
        m.d.comb += Assume(rst == Initial())
        req, held = free_requester(m, a.bus.ack)
        for n, v in req.items():
            m.d.comb += [getattr(a.bus, n).eq(v), getattr(b.bus, n).eq(v)]
        start = AnySeq(1)
        m.d.comb += [a.start.eq(start), b.start.eq(start)]
        # start is not raised during a request, as in the coprocessor, where START is a
        # request of its own (DecoderState's contract; else a table commit could store
        # into a decode)
        m.d.comb += Assume(~(start & a.bus.valid))
        with m.If(~rst):
            m.d.comb += Assert((a.bus.ack == b.bus.ack) & (a.bus.rdata == b.bus.rdata)
                               & (a.bus.err == b.bus.err) & (a.busy == b.busy)
                               & (a.irq == b.irq))
        # covers: a collision while busy after the clear that follows reset (a decode),
        # one while idle after a TABLE_CTRL write (the commit's store); each followed by
        # a read the two answer alike
        rm = register_map(self.params)
        status = rm["STATUS"]
        in_decode = collided_in_decode(m, probe, a.busy)
        table_ctrl = rm["TABLE_CTRL"].offset
        committed = ever(m, ~rst & a.bus.ack & a.bus.write & ~a.bus.err
                          & (a.bus.addr == table_ctrl), "committed")
        idle = ever(m, ~rst & probe & ~a.busy & committed, "idle")
        read = ~rst & a.bus.ack & ~a.bus.write & ~a.bus.err
        done, created = (a.bus.rdata[status.field(f).lsb] for f in ("DONE", "CREATED"))
        ended = read & (a.bus.addr == status.offset) & done
        m.d.comb += [Cover(in_decode & ended), Cover(idle & read)]
        if self.deep_covers:
            m.d.comb += Cover(in_decode & ended & ~created)
        return m


class CoprocessorCollisionProperties(wiring.Component):
    """:class:`CollisionProperties` for the coprocessor's shared engine, whose decoders
    read the table through the gated port (the block RAM's output reset,
    :class:`~.memory.NeuronMemory` ``read_gate``): two coprocessors of ``count``
    decoders of one shape side by side behind one free AXI4-Lite manager (each VALID
    held with its payload until READY), in the second every read that follows a
    collision arbitrary.

    Asserted: after reset the two drive every AXI4-Lite output, irq, irqs and busy
    alike. Covered: an arbitrary read value while a decoder is busy after the clear,
    then a read response.
    """

    def __init__(self, params, *, count=2):
        self.params = params
        self.count = count
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        probe = Signal()
        shapes = [self.params] * self.count
        m.submodules.a = a = Coprocessor(decoders=shapes)
        m.submodules.b = b = Coprocessor(decoders=shapes, collision_probe=probe)
        rst = ResetSignal()
        m.d.comb += Assume(rst == Initial())
        for (_, member, va), (_, _, vb) in zip(a.s_axil.signature.flatten(a.s_axil),
                                               b.s_axil.signature.flatten(b.s_axil)):
            if member.flow == wiring.In:        # the manager's: free, the same to both
                x = AnySeq(Shape.cast(va.shape()))
                m.d.comb += [va.eq(x), vb.eq(x)]
            else:
                with m.If(~rst):
                    m.d.comb += Assert(Value.cast(va) == Value.cast(vb))
        axi = a.s_axil
        for waiting, steady in (
                held_until_ready(m, axi.awvalid, axi.awready, [axi.awaddr], "aw"),
                held_until_ready(m, axi.wvalid, axi.wready, [axi.wdata, axi.wstrb], "w"),
                held_until_ready(m, axi.arvalid, axi.arready, [axi.araddr], "ar")):
            with m.If(~rst & waiting):
                m.d.comb += Assume(steady)
        with m.If(~rst):
            m.d.comb += Assert((a.irq == b.irq) & (a.irqs == b.irqs) & (a.busy == b.busy))
        in_decode = collided_in_decode(m, probe, a.busy)
        m.d.comb += Cover(in_decode & axi.rvalid & axi.rready & ~a.busy)
        return m
