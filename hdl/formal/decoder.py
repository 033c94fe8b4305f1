"""Properties of one decoder: the busy bound, refused writes, the active list, the
reset values (:class:`DecoderProperties`, :class:`BusyWriteProperties`,
:class:`ResetProperties`)."""

from amaranth import *
from amaranth.hdl import Assert, Assume, Cover
from amaranth.hdl._ast import AnySeq, Initial
from amaranth.lib import wiring

from ..contract.model import ArmDecoderModel, decode_cycles
from ..contract.params import (INDEX_NONE, NORM_CYCLES, REQUEST_CYCLES, SCAN_LATENCY,
                               UPDATE_LATENCY)
from ..contract.regmap import OFF_ACTIVE, register_map
from ..rtl.control import Phase
from ..rtl.decoder_state import DecoderState
from .harness import ever, free_decoder, free_requester

__all__ = ["DecoderProperties", "BusyWriteProperties", "ResetProperties", "busy_bound"]


def busy_bound(params):
    """The most cycles STATUS.BUSY lasts: a decode that scans a full table and updates
    all N neurons, with the request's cycles before the engine starts (a clear is
    shorter)."""
    return decode_cycles(params, params.neurons) + REQUEST_CYCLES


def _busy_for(m, dut, params):
    """The cycles BUSY has been high, up to the last cycle, asserted within
    :func:`busy_bound`."""
    busy_for = Signal(range(busy_bound(params) + 2))
    m.d.sync += busy_for.eq(Mux(dut.busy, busy_for + 1, 0))
    m.d.comb += Assert(busy_for <= busy_bound(params))
    return busy_for


def _refused_writes(m, dut, held):
    """Assert: a write request that arrives while BUSY gets ``err``."""
    bus = dut.bus
    refused = Signal()
    with m.If(bus.valid & ~held):
        m.d.sync += refused.eq(bus.write & dut.busy)
    with m.If(~ResetSignal() & bus.ack & refused):
        m.d.comb += Assert(bus.err)


def _busy_invariants(m, dut, params, busy_for):
    """Assert what makes BUSY's bound inductive (``pdr`` proves the ``busy`` group with
    them in about 20 s; it was not run to an end without them): the control unit's
    phase is one of the six and its counter within the phase's range; the request's
    ``serving`` is the engine's busy, and a request waits only while the engine is
    idle; H (the engine's ``rows``) is at most N/L; the control unit's count of the decode's cycles
    follows its counter (NORM: k + 1, SCAN: NORM_CYCLES + k + 1, DECIDE: NORM_CYCLES + R
    + SCAN_LATENCY + 1, UPDATE: one more a cycle), ``scan_end`` is SCAN's last cycle, a
    decode updates at most N neurons (UPDATE's last k at most N + UPDATE_LATENCY - 2);
    and the cycles BUSY has been high are at most the engine's (CLEAR's counter, the
    decode's count) and the request's."""
    p = params
    ctl, req, rows = dut.engine.control, dut.state.request, dut.engine.port.rows
    phase, k, cycles = ctl.phase, ctl.k, ctl.cycles
    m.d.comb += [
        Assert(phase <= Phase.UPDATE),
        Assert(req.serving == ctl.busy),
        Assert(~(req.req_start & req.req_clear)),
        Assert(rows <= p.depth),
    ]
    with m.If(req.req_start | req.req_clear):
        m.d.comb += Assert(phase == Phase.IDLE)
    with m.If(phase >= Phase.NORM):
        m.d.comb += Assert(busy_for < cycles + REQUEST_CYCLES)
    scan_last = rows + SCAN_LATENCY - 1
    with m.Switch(phase):
        with m.Case(Phase.CLEAR):
            m.d.comb += [Assert(k < p.depth), Assert(busy_for <= k + REQUEST_CYCLES)]
        with m.Case(Phase.IDLE):
            with m.If(dut.busy):
                m.d.comb += Assert(busy_for < REQUEST_CYCLES)
        with m.Case(Phase.NORM):
            m.d.comb += [Assert(k < NORM_CYCLES), Assert(cycles == k + 1)]
        with m.Case(Phase.SCAN):
            m.d.comb += [Assert(k <= scan_last), Assert(ctl.scan_end == (k == scan_last)),
                         Assert(cycles == NORM_CYCLES + 1 + k)]
        with m.Case(Phase.DECIDE):
            m.d.comb += [Assert(cycles == NORM_CYCLES + scan_last + 2),
                         Assert(dut.engine.neuron_unit.updates <= p.neurons)]
        with m.Case(Phase.UPDATE):
            m.d.comb += [Assert(k <= ctl.last),
                         Assert(ctl.last <= p.neurons + UPDATE_LATENCY - 2),
                         Assert(cycles == NORM_CYCLES + scan_last + 3 + k)]


class DecoderProperties(wiring.Component):
    """One decoder (:class:`~.decoder.DecoderCore`: its state and its own engine) behind a
    free register bus, for a small shape.

    Assumed: reset in the first cycle; a requester that holds a request (address,
    direction, data, strobes) until ``ack``. ``start`` is free.

    Asserted, by group (``properties``, :attr:`PROPERTIES`; each group can be proven on
    its own, which ABC's ``pdr`` does much faster than all at once):

    - ``busy``: a decode or a clear ends: BUSY never lasts longer than
      :func:`busy_bound` (a decode of a full table that updates all N neurons, and the
      request's cycles; CLEAR takes N/L); a write request that arrives while BUSY gets
      ``err``; with the invariants that make the bound inductive (the control unit's
      phases, counter and cycle count, the request, H and u in range:
      :func:`_busy_invariants`);
    - ``cycles``: the exact cycle count (``docs/arm-decoder.md``, section 9): a decode
      that starts with R = ceil(H/L) (the engine's ``rows``) and writes u neurons back
      in UPDATE ends with CYCLES = NORM_CYCLES + R + SCAN_LATENCY + 1, + u +
      UPDATE_LATENCY - 1 when u > 0 (:func:`~.contract.model.pipeline_cycles`), u <= N
      (with ``busy``'s bound and invariants as well, which pdr may use);
    - ``count``: RESULT.COUNT read after that decode is u less the pruned neuron, or 1
      when it created one (u = 0), and the engine appends exactly that many neurons to
      the active list in the decode;
    - ``list``: each neuron the engine appends is below N and appended once;
    - ``readback``: what ACTIVE reads after the decode while DONE: those neurons, in
      order, then 0xFFFF (reading the list back makes each step of a bounded check
      several times dearer for the solver);
    - ``high``: H bounds every valid word the engine writes: after a decode, each lies
      in a word below the engine's ``rows``;
    - ``ranges``: STATUS.USED <= N, RESULT.COUNT <= N, and every index that EVENTS and
      ACTIVE report is below N or 0xFFFF (none).

    Covered: a decode that creates a neuron and one that updates (DONE, nothing
    created); with ``deep_covers``, also one with two active neurons and a prune (a
    third decode: depth 42 with boolector, docs/verification.md); with ``full_cover``,
    a decode that finds the memory full (STATUS.FULL: N = 2, depth 40).
    """

    #: The groups of assertions, in the order above.
    PROPERTIES = ("busy", "cycles", "count", "list", "readback", "high", "ranges")

    def __init__(self, params, *, properties=PROPERTIES, deep_covers=False,
                 full_cover=False):
        unknown = set(properties) - set(self.PROPERTIES)
        if unknown:
            raise ValueError(f"properties: {', '.join(sorted(unknown))} unknown; the groups "
                             f"are {', '.join(self.PROPERTIES)}")
        self.params = params
        self.properties = frozenset(properties)
        self.deep_covers = deep_covers
        self.full_cover = full_cover
        super().__init__({})

    def elaborate(self, platform):
        p = self.params
        rm = register_map(p)
        m = Module()
        dut, held = free_decoder(m, p)
        bus = dut.bus
        rst = ResetSignal()
        m.d.comb += Assume(rst == Initial())
        on = self.properties.__contains__

        def asserts(group, *checks):
            """The ``checks`` if ``group`` is asserted (the shadow logic stays)."""
            return [Assert(c) for c in checks] if on(group) else []

        if on("busy") or on("cycles"):
            _busy_invariants(m, dut, p, _busy_for(m, dut, p))
        if on("busy"):
            _refused_writes(m, dut, held)
        new = bus.valid & ~held
        read = bus.ack & ~bus.write & ~bus.err & ~rst
        addr = bus.addr
        status, result, events = rm["STATUS"], rm["RESULT"], rm["EVENTS"]
        f = lambda r, name: bus.rdata[r.field(name).lsb:r.field(name).lsb + r.field(name).width]  # noqa: E731

        def index_ok(v):
            return (v < p.neurons) | (v == INDEX_NONE)

        # The exact cycle count, from what the engine is given (R) and does (u).
        eng = dut.engine.port
        norm_last = Signal()
        m.d.sync += norm_last.eq(eng.norm)
        begins = eng.norm & ~norm_last
        r0 = Signal.like(eng.rows)
        updating = eng.writing & ~eng.decide        # UPDATE
        written = sum(eng.wr_en[l] for l in range(p.lanes))
        u = Signal(range(p.neurons + 2))            # write-backs so far in UPDATE
        u_all = u + Mux(updating, written, 0)
        pruned_here = Signal()
        with m.If(begins):
            m.d.sync += [r0.eq(eng.rows), u.eq(0), pruned_here.eq(0)]
        with m.Elif(updating):
            m.d.sync += u.eq(u_all)
        with m.If(eng.set_pruned):
            m.d.sync += pruned_here.eq(1)
        base = NORM_CYCLES + r0 + SCAN_LATENCY + 1
        with m.If(~rst & eng.finish):
            m.d.comb += asserts("cycles", u_all <= p.neurons, eng.cycles == Mux(
                u_all == 0, base, base + u_all + UPDATE_LATENCY - 1))
        # RESULT.COUNT of the last decode (none since: a decode or a clear ends this).
        last = Signal()
        want = Signal(range(p.neurons + 1))
        want_now = Signal.like(want)                 # in the finish cycle
        m.d.comb += want_now.eq(Mux(u_all == 0, 1, u_all - (pruned_here | eng.set_pruned)))
        with m.If(eng.finish):
            m.d.sync += [last.eq(1), want.eq(want_now)]
        with m.Elif(begins | eng.clearing):
            m.d.sync += last.eq(0)
        asked_last = Signal()                        # the read was asked after it
        asked_done = Signal()                        # ... and while not BUSY (DONE)
        with m.If(new):
            m.d.sync += [asked_last.eq(last), asked_done.eq(last & ~dut.busy)]
        with m.If(read & asked_last & (addr == result.offset)):
            m.d.comb += asserts("count", f(result, "COUNT") == want)
        # The active list: the neurons the engine appends in a decode (each below N,
        # none twice, as many as RESULT.COUNT), read back from ACTIVE after it while
        # DONE (it is defined only then, docs/arm-decoder.md), in order, 0xFFFF past
        # COUNT.
        listed = Array(Signal(p.index_bits, name=f"listed{j}") for j in range(p.neurons))
        appended = Signal(range(p.neurons + 2))
        with m.If(begins):
            m.d.sync += appended.eq(0)
        with m.Elif(eng.append):
            m.d.sync += [appended.eq(appended + 1), listed[appended].eq(eng.append_idx)]
            m.d.comb += asserts("list", (appended < p.neurons) & (eng.append_idx < p.neurons))
            for j in range(p.neurons):
                with m.If(j < appended):
                    m.d.comb += asserts("list", listed[j] != eng.append_idx)
        with m.If(~rst & eng.finish):
            m.d.comb += asserts("count", appended + eng.append == want_now)
        for k in range(p.active_words if on("readback") else 0):
            with m.If(read & asked_done & (addr == OFF_ACTIVE + 4 * k)):
                for h, half in enumerate((bus.rdata[:16], bus.rdata[16:])):
                    j = 2 * k + h
                    m.d.comb += Assert(half == Mux(j < want, listed[j], INDEX_NONE))
        # H bounds the valid words the engine writes.
        reach = Signal(range(p.depth + 1))           # words up to the highest valid write
        with m.If(eng.clearing):
            m.d.sync += reach.eq(0)
        for l in range(p.lanes):
            with m.If(eng.wr_en[l] & eng.wr_data[l].valid & (eng.wr_addr[l] >= reach)):
                m.d.sync += reach.eq(eng.wr_addr[l] + 1)
        with m.If(~rst & ~dut.busy):
            m.d.comb += asserts("high", reach <= eng.rows)

        with m.If(read & (addr == status.offset)):
            m.d.comb += asserts("ranges", f(status, "USED") <= p.neurons)
        with m.If(read & (addr == result.offset)):
            m.d.comb += asserts("ranges", f(result, "COUNT") <= p.neurons)
        with m.If(read & (addr == events.offset)):
            m.d.comb += asserts("ranges", index_ok(f(events, "CREATED"))
                                & index_ok(f(events, "PRUNED")))
        with m.If(read & (addr >= OFF_ACTIVE)):
            m.d.comb += asserts("ranges", index_ok(bus.rdata[:16]) & index_ok(bus.rdata[16:]))
        # Not vacuous: the decodes that matter happen.
        m.d.comb += [
            Cover(read & (addr == events.offset) & (f(events, "CREATED") != INDEX_NONE)),
            Cover(read & (addr == status.offset) & f(status, "DONE") & ~f(status, "CREATED")),
        ]
        if self.deep_covers:
            m.d.comb += [
                Cover(read & asked_last & (addr == result.offset) & (f(result, "COUNT") >= 2)),
                Cover(read & (addr == status.offset) & f(status, "PRUNED")),
            ]
        if self.full_cover:
            m.d.comb += Cover(read & (addr == status.offset) & f(status, "FULL"))
        return m


class BusyWriteProperties(wiring.Component):
    """A write refused while BUSY changes nothing: two decoders' states (:class:`~.
    decoder_state.DecoderState`, a small shape) side by side, driven alike by one free
    register-bus requester, one free decode engine and one free ``start``, except that
    the solver may withhold from the second any write that reaches the first while it is
    BUSY (the first refuses it).

    Asserted: at every cycle the two answer the bus alike (outside the withheld
    transaction), drive every signal towards the engine alike (registers, memory read
    data, the LFSR's draw), and agree on BUSY and irq. So no refused write, to any
    address, can change a register, the table, the LFSR or a result, now or later.
    """

    def __init__(self, params):
        self.params = params
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        m.submodules.a = a = DecoderState(self.params)
        m.submodules.b = b = DecoderState(self.params)
        rst = ResetSignal()
        m.d.comb += Assume(rst == Initial())
        # One free engine for both; what each state drives towards it must agree.
        for (_, member, va), (_, _, vb) in zip(a.engine.signature.flatten(a.engine),
                                                  b.engine.signature.flatten(b.engine)):
            if member.flow == wiring.In:
                x = AnySeq(Shape.cast(va.shape()))
                m.d.comb += [va.eq(x), vb.eq(x)]
            else:
                # (in the reset cycle the memories' read registers hold any value)
                with m.If(~rst):
                    m.d.comb += Assert(Value.cast(va) == Value.cast(vb))
        start = AnySeq(1)
        m.d.comb += [a.start.eq(start), b.start.eq(start)]
        # One requester: a request is held until the first state acknowledges it.
        req, held = free_requester(m, a.bus.ack)
        # Withhold from b a write that a sees while BUSY, until a acknowledges it.
        withhold = AnySeq(1)
        withheld = Signal()
        skip = Signal()
        m.d.comb += skip.eq(withheld | (req["valid"] & ~held & req["write"] & a.busy & withhold))
        with m.If(skip & a.bus.ack):
            m.d.sync += withheld.eq(0)
        with m.Elif(skip):
            m.d.sync += withheld.eq(1)
        for n, v in req.items():
            m.d.comb += getattr(a.bus, n).eq(v)
            m.d.comb += getattr(b.bus, n).eq(v & ~skip if n == "valid" else v)
        with m.If(skip & a.bus.ack):
            m.d.comb += Assert(a.bus.err)           # it was refused
        with m.If(~skip):
            m.d.comb += Assert((a.bus.ack == b.bus.ack) & (a.bus.rdata == b.bus.rdata)
                               & (a.bus.err == b.bus.err))
        m.d.comb += Assert((a.busy == b.busy) & (a.irq == b.irq))
        # Not vacuous: a write withheld, then a read answered by both.
        did = ever(m, skip, "did")
        m.d.comb += Cover(did & ~skip & a.bus.ack & ~a.bus.write)
        return m


class ResetProperties(wiring.Component):
    """Reset from any state: one decoder (:class:`~.decoder.DecoderCore`, a small shape)
    driven by a free requester and a free ``start``, with its reset free too (high in
    the first cycle, then whenever the solver likes, in the middle of a decode, a clear
    or a transaction).

    Asserted: after every reset, until the first write request is acknowledged or
    ``start`` rises, every register reads back the golden model's reset value (a fresh
    :class:`~.contract.model.ArmDecoderModel` of the shape), but for STATUS.BUSY (the
    clear after reset is running for N/L cycles). So whatever ran before, a reset leaves
    no trace a firmware can see.

    Covered: such a read of DECODES, LFSR and STATUS after a reset that came while a
    decode ran (BUSY again after the clear), and of DECODES after one that came after a
    decode had ended, so the property is not vacuous.
    """

    def __init__(self, params):
        self.params = params
        super().__init__({})

    def elaborate(self, platform):
        p = self.params
        rm = register_map(p)
        model = ArmDecoderModel(p)
        m = Module()
        dut, _ = free_decoder(m, p)
        bus = dut.bus
        rst = ResetSignal()
        m.d.comb += Assume(~Initial() | rst)         # reset in the first cycle, then free
        # pristine: a reset, and since then no write acknowledged and no start (the
        # harness's own registers must not be reset with the decoder: reset_less)
        pristine = Signal(reset_less=True)
        touched = (bus.ack & bus.write) | dut.start
        m.d.sync += pristine.eq(rst | (pristine & ~touched))
        # before: the phase at the last reset: a decode ran (BUSY again after the clear
        # that follows a reset: 2) or had ended (BUSY low again: 3); for the covers
        phase, before = Signal(2, reset_less=True), Signal(2, reset_less=True)
        with m.If(rst):
            m.d.sync += [phase.eq(0), before.eq(phase)]
        with m.Elif((phase == 0) & ~dut.busy):
            m.d.sync += phase.eq(1)
        with m.Elif((phase == 1) & dut.busy):
            m.d.sync += phase.eq(2)
        with m.Elif((phase == 2) & ~dut.busy):
            m.d.sync += phase.eq(3)
        read = pristine & ~rst & bus.ack & ~bus.write & ~bus.err
        busy_bit = rm["STATUS"].field("BUSY")
        for r in rm:
            value, _ = model.read(r.offset)
            mask = 0xFFFFFFFF
            if r.name == "STATUS":
                mask &= ~busy_bit.mask
            with m.If(read & (bus.addr == r.offset)):
                m.d.comb += Assert((bus.rdata & mask) == (value & mask))
        for name in ("DECODES", "LFSR", "STATUS"):
            m.d.comb += Cover(read & (before >= 2) & (bus.addr == rm[name].offset))
        m.d.comb += Cover(read & (before == 3) & (bus.addr == rm["DECODES"].offset))
        return m
