"""The board top: :class:`~.bridge.BridgeTop` on a platform's UART and LED pins, with
the power-on reset of a board without a reset button."""

from amaranth import *
from amaranth.build import ResourceError
from amaranth.lib import io, wiring
from amaranth.lib.wiring import Out

from ..contract.bridge import DEFAULT_BAUD
from ..contract.errors import MbaError
from .bridge import BridgeTop

__all__ = ["ResetRelease", "PowerOnReset", "BoardTop"]


class ResetRelease(wiring.Component):
    """A reset held for the first ``cycles`` cycles after configuration: a counter in a
    reset-less domain (configuration sets it to 0), stopped at ``cycles``.

    Attributes
    ----------
    rst : Out(1)
        High in cycles 0 to ``cycles - 1``, low from then on.
    """

    def __init__(self, *, cycles=16):
        if not isinstance(cycles, int) or isinstance(cycles, bool) or cycles < 1:
            raise TypeError(f"cycles must be an integer >= 1, not {cycles!r}")
        self.cycles = cycles
        super().__init__({"rst": Out(1)})

    def elaborate(self, platform):
        m = Module()
        count = Signal(range(self.cycles + 1))
        held = count < self.cycles
        with m.If(held):
            m.d.sync += count.eq(count + 1)
        m.d.comb += self.rst.eq(held)
        return m


class PowerOnReset(Elaboratable):
    """The ``sync`` domain of a board without a reset button (the ULX3S): the board's
    clock, and a synchronous reset held for the first 16 cycles after configuration
    (:class:`ResetRelease`, in a reset-less domain of the same clock).

    Lattice's own default domain is reset-less (the global set/reset initialises every
    flip-flop), which leaves the neuron table's gated read register with an initial
    value and no reset, a register yosys cannot fold into the ECP5's block RAM; with a
    reset, the top has the same kind of ``sync`` domain as on the other boards.
    """

    def elaborate(self, platform):
        m = Module()
        clk = platform.request(platform.default_clk, dir="-")
        m.submodules.clk_buf = buf = io.Buffer("i", clk)
        m.domains.sync = ClockDomain("sync")
        m.domains.por = ClockDomain("por", reset_less=True)
        m.d.comb += [ClockSignal("sync").eq(buf.i), ClockSignal("por").eq(buf.i)]
        m.submodules.release = release = DomainRenamer("por")(ResetRelease(cycles=16))
        m.d.comb += ResetSignal("sync").eq(release.rst)
        return m


class BoardTop(Elaboratable):
    """The board top: :class:`BridgeTop` on a platform's ``uart`` 0 and ``led`` pins.

    Parameters
    ----------
    decoders, learning
        As for :class:`~.coprocessor.Coprocessor`.
    baud : int
        UART bit rate.
    """

    def __init__(self, *, decoders=None, learning=None, baud=DEFAULT_BAUD):
        self.decoders = decoders
        self.learning = learning
        self.baud = baud

    def elaborate(self, platform):
        m = Module()
        if platform.default_rst is None:
            m.submodules.power_on = PowerOnReset()
        freq = platform.default_clk_frequency
        divisor = round(freq / self.baud)
        if divisor < 4 or abs(freq / divisor - self.baud) > 0.02 * self.baud:
            raise MbaError(f"a {freq / 1e6:g} MHz clock cannot make {self.baud} baud "
                           f"within 2%")
        leds = []
        while True:
            try:
                port = platform.request("led", len(leds), dir="-")
            except ResourceError:
                break
            leds.append(io.Buffer("o", port))
            m.submodules[f"led{len(leds) - 1}"] = leds[-1]
        if not leds:
            raise MbaError(f"platform {type(platform).__name__} has no LEDs")
        uart = platform.request("uart", 0, dir={"rx": "-", "tx": "-"})
        m.submodules.uart_rx = rx = io.Buffer("i", uart.rx)
        m.submodules.uart_tx = tx = io.Buffer("o", uart.tx)
        m.submodules.top = top = BridgeTop(divisor=divisor, decoders=self.decoders,
                                           learning=self.learning, leds=len(leds))
        m.d.comb += [top.rx.eq(rx.i), tx.o.eq(top.tx)]
        m.d.comb += [led.o.eq(top.led[i]) for i, led in enumerate(leds)]
        return m
