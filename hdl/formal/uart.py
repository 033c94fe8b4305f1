"""Properties of the UART (:mod:`~hdl.rtl.uart`): the transmitter's frame timing, the
receiver's start-bit check, and the two back to back."""

from amaranth import *
from amaranth.hdl import Assert, Assume, Cover
from amaranth.hdl._ast import AnySeq, Initial
from amaranth.lib import wiring

from ..rtl.uart import UartRx, UartTx
from .harness import ever

__all__ = ["UartTxProperties", "UartRxGlitchProperties", "UartLoopbackProperties"]


def _bit_clock(m, divisor, run, name):
    """Two counters of a frame that starts when ``run`` rises: the bit (0 the start bit,
    9 the stop bit, 10 after it) and the cycle within it; both hold at 0 while idle."""
    bit = Signal(range(11), name=f"{name}_bit")
    phase = Signal(range(divisor), name=f"{name}_phase")
    with m.If(run):
        with m.If(phase == divisor - 1):
            m.d.sync += [phase.eq(0), bit.eq(bit + 1)]
        with m.Else():
            m.d.sync += phase.eq(phase + 1)
    return bit, phase


class UartTxProperties(wiring.Component):
    """The transmitter (:class:`~hdl.rtl.uart.UartTx`) driven by a free ``data`` and
    ``start``.

    Asserted: the line is high and ``ready`` high while idle; from the cycle after a
    byte is taken, the line is low for ``divisor`` cycles (the start bit), then each
    data bit, LSB first, for ``divisor`` cycles, then high for ``divisor`` cycles (the
    stop bit), ``ready`` low throughout and high in the cycle after; the byte sent is
    the byte taken.

    Covered: two bytes back to back (the second taken in the cycle ``ready`` rises), and
    a byte with its last data bit low.
    """

    def __init__(self, *, divisor=4):
        self.divisor = divisor
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        d = self.divisor
        m.submodules.dut = dut = UartTx(divisor=d)
        rst = ResetSignal()
        m.d.comb += [Assume(rst == Initial()), dut.data.eq(AnySeq(8)), dut.start.eq(AnySeq(1))]
        taken = dut.start & dut.ready
        byte = Signal(8)
        sending = Signal()
        bit, phase = _bit_clock(m, d, sending, "tx")
        with m.If(taken):
            m.d.sync += [byte.eq(dut.data), sending.eq(1), bit.eq(0), phase.eq(0)]
        with m.Elif(sending & (bit == 9) & (phase == d - 1)):
            m.d.sync += [sending.eq(0), bit.eq(0), phase.eq(0)]
        frame = Cat(C(0, 1), byte, C(1, 1))
        with m.If(~rst):
            m.d.comb += Assert(dut.ready == ~sending)
            with m.If(sending):
                m.d.comb += Assert(dut.tx == frame.bit_select(bit, 1))
            with m.Else():
                m.d.comb += Assert(dut.tx == 1)
        was_ready = Signal()
        m.d.sync += was_ready.eq(dut.ready)
        second = ever(m, ~rst & taken, "one_taken")
        m.d.comb += [Cover(second & taken & ~was_ready),
                     Cover(sending & (bit == 8) & ~dut.tx)]
        return m


class UartRxGlitchProperties(wiring.Component):
    """The receiver (:class:`~hdl.rtl.uart.UartRx`) on a line that only glitches: every
    low pulse shorter than half a bit, and at least a bit of high line between two.

    Asserted: no byte, ever, and not even a confirmed start bit (``busy`` stays low,
    which makes the property inductive). Covered: a glitch of the longest such length
    after the receiver has been idle for a bit, so that it did see a start edge (the
    receiver's reset state is idle with the line high).
    """

    def __init__(self, *, divisor=4):
        self.divisor = divisor
        #: The longest low pulse assumed: shorter than half a bit.
        self.longest = (divisor + 1) // 2 - 1
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        d = self.divisor
        m.submodules.dut = dut = UartRx(divisor=d)
        rst = ResetSignal()
        line = AnySeq(1)
        m.d.comb += [Assume(rst == Initial()), dut.rx.eq(line)]
        low = Signal(range(d + 2))          # the current low pulse so far, or 0
        high = Signal(range(d + 2), init=d)  # the high line since the last pulse
        m.d.sync += [low.eq(Mux(line, 0, low + 1)),
                     high.eq(Mux(line, Mux(high == d, d, high + 1), 0))]
        m.d.comb += [Assume(line | (low < self.longest)),            # this pulse stays short
                     Assume(line | (low != 0) | (high == d))]        # and starts after a bit
        with m.If(~rst):
            m.d.comb += [Assert(~dut.valid), Assert(~dut.busy)]
        # the longest glitch, and a bit later: the receiver did see it and let it go
        seen = ever(m, ~rst & (low == self.longest) & line, "longest_glitch")
        m.d.comb += Cover(seen & (high == d))
        return m


class UartLoopbackProperties(wiring.Component):
    """A transmitter into a receiver of the same divisor, a free byte stream into the
    transmitter.

    Asserted: each byte the receiver gives is the last byte the transmitter took, and
    it gives one for each byte taken (the count of taken bytes minus received ones is
    0, or 1 while a frame is on its way). Covered: a byte received, 0xA5."""

    def __init__(self, *, divisor=4):
        self.divisor = divisor
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        d = self.divisor
        m.submodules.tx = tx = UartTx(divisor=d)
        m.submodules.rx = rx = UartRx(divisor=d)
        rst = ResetSignal()
        m.d.comb += [Assume(rst == Initial()), tx.data.eq(AnySeq(8)), tx.start.eq(AnySeq(1)),
                     rx.rx.eq(tx.tx)]
        taken = tx.start & tx.ready
        last = Signal(8)
        ahead = Signal(2)                    # bytes taken and not yet received
        with m.If(taken):
            m.d.sync += last.eq(tx.data)
        m.d.sync += ahead.eq(ahead + taken - rx.valid)
        with m.If(~rst):
            m.d.comb += Assert(ahead <= 1)
            with m.If(rx.valid):
                m.d.comb += Assert((rx.data == last) & (ahead == 1))
        m.d.comb += Cover(~rst & rx.valid & (rx.data == 0xA5))
        return m
