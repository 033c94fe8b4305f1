"""The UART: an 8N1 receiver and transmitter, ``divisor`` clock cycles per bit."""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["UartRx", "UartTx"]


class UartRx(wiring.Component):
    """8N1 receiver: ``divisor`` clock cycles per bit, each bit sampled in its middle.

    The start bit is sampled again in its middle: a low glitch shorter than half a bit
    starts no byte.

    Attributes
    ----------
    rx : In(1)
        The line (idle high); synchronised here.
    data : Out(8)
    valid : Out(1)
        One cycle with each received byte (a byte whose stop bit is low is dropped).
    busy : Out(1)
        A start bit was confirmed: the byte's bits are being sampled.
    """

    def __init__(self, *, divisor):
        if not isinstance(divisor, int) or divisor < 4:
            raise TypeError(f"divisor must be an integer >= 4, not {divisor!r}")
        self.divisor = divisor
        super().__init__({"rx": In(1, init=1), "data": Out(8), "valid": Out(1),
                          "busy": Out(1)})

    def elaborate(self, platform):
        m = Module()
        d = self.divisor
        sync1 = Signal(init=1)
        line = Signal(init=1)
        m.d.sync += [sync1.eq(self.rx), line.eq(sync1)]
        timer = Signal(range(d))
        bits = Signal(4)
        shift = Signal(8)
        with m.FSM():
            with m.State("IDLE"):
                with m.If(~line):
                    m.d.sync += [timer.eq(d // 2 - 1), bits.eq(0)]
                    m.next = "START"
            with m.State("START"):
                with m.If(timer != 0):
                    m.d.sync += timer.eq(timer - 1)
                with m.Elif(line):                  # high again at mid-bit: a glitch
                    m.next = "IDLE"
                with m.Else():
                    m.d.sync += timer.eq(d - 1)
                    m.next = "DATA"
            with m.State("DATA"):
                m.d.comb += self.busy.eq(1)
                with m.If(timer != 0):
                    m.d.sync += timer.eq(timer - 1)
                with m.Else():
                    m.d.sync += [shift.eq(Cat(shift[1:], line)), bits.eq(bits + 1),
                                 timer.eq(d - 1)]
                    with m.If(bits == 7):
                        m.next = "STOP"
            with m.State("STOP"):
                m.d.comb += self.busy.eq(1)
                with m.If(timer != 0):
                    m.d.sync += timer.eq(timer - 1)
                with m.Else():
                    m.d.comb += [self.valid.eq(line), self.data.eq(shift)]
                    m.next = "IDLE"
        return m


class UartTx(wiring.Component):
    """8N1 transmitter.

    Attributes
    ----------
    tx : Out(1)
    data : In(8)
    start : In(1)
        Send ``data`` (taken when ``ready``).
    ready : Out(1)
    """

    def __init__(self, *, divisor):
        if not isinstance(divisor, int) or divisor < 4:
            raise TypeError(f"divisor must be an integer >= 4, not {divisor!r}")
        self.divisor = divisor
        super().__init__({"tx": Out(1, init=1), "data": In(8), "start": In(1),
                          "ready": Out(1)})

    def elaborate(self, platform):
        m = Module()
        d = self.divisor
        timer = Signal(range(d))
        frame = Signal(10, init=0x3FF)   # stop, data, start, shifted out LSB first
        left = Signal(range(11))
        m.d.comb += [self.tx.eq(frame[0]), self.ready.eq(left == 0)]
        with m.If(left == 0):
            with m.If(self.start):
                m.d.sync += [frame.eq(Cat(C(0, 1), self.data, C(1, 1))), left.eq(10),
                             timer.eq(d - 1)]
        with m.Elif(timer != 0):
            m.d.sync += timer.eq(timer - 1)
        with m.Else():
            m.d.sync += [frame.eq(Cat(frame[1:], C(1, 1))), left.eq(left - 1),
                         timer.eq(d - 1)]
        return m
