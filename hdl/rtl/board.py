"""The board top: :class:`~.bridge.BridgeTop` on a platform's UART and LED pins; on
an ECP5 board (no reset pin in the platform) a PLL clock and a reset from the PLL's lock
and a user button (:class:`ECP5ClockReset`)."""

from amaranth import *
from amaranth.build import ResourceError
from amaranth.lib import io, wiring
from amaranth.lib.cdc import FFSynchronizer
from amaranth.lib.wiring import In, Out

from ..contract.bridge import DEFAULT_BAUD, ECP5_CLOCK_HZ
from ..contract.errors import MbaError
from .bridge import BridgeTop

__all__ = ["Debouncer", "BoardReset", "pll_dividers", "ECP5ClockReset", "design_clock_hz",
           "BoardTop"]


class Debouncer(wiring.Component):
    """A push button's level, synchronised (two flip-flops) and debounced: ``pressed``
    takes the synchronised level once it has differed from ``pressed`` for ``cycles``
    cycles in a row, so a bounce shorter than that is never seen.

    Attributes
    ----------
    button : In(1)
        The pin, asynchronous to the clock, high while pressed.
    pressed : Out(1)
        The debounced level; 0 from configuration.
    """

    def __init__(self, *, cycles):
        if not isinstance(cycles, int) or isinstance(cycles, bool) or cycles < 1:
            raise TypeError(f"cycles must be an integer >= 1, not {cycles!r}")
        self.cycles = cycles
        #: cycles the synchronised level has differed from ``pressed`` (a property's view)
        self.count = Signal(range(cycles))
        super().__init__({"button": In(1), "pressed": Out(1)})

    def elaborate(self, platform):
        m = Module()
        level = Signal()
        m.submodules.sync = FFSynchronizer(self.button, level, stages=2)
        count = self.count
        with m.If(level == self.pressed):
            m.d.sync += count.eq(0)
        with m.Elif(count == self.cycles - 1):
            m.d.sync += [self.pressed.eq(level), count.eq(0)]
        with m.Else():
            m.d.sync += count.eq(count + 1)
        return m


class BoardReset(wiring.Component):
    """The reset of a board's ``sync`` domain, made in a reset-less domain of the same
    clock (configuration sets its registers to 0): held from configuration, while the
    clock is not locked, while the user's reset button is pressed (a
    :class:`Debouncer`), and for ``cycles`` cycles after the last of these ends. Every
    input is synchronised, so the reset rises and falls on the clock.

    Attributes
    ----------
    locked : In(1)
        The clock generator's lock, asynchronous to the clock.
    button : In(1)
        The reset button's pin, high while pressed.
    rst : Out(1)
        The ``sync`` domain's synchronous reset.
    """

    def __init__(self, *, cycles=16, debounce_cycles=1 << 20):
        if not isinstance(cycles, int) or isinstance(cycles, bool) or cycles < 1:
            raise TypeError(f"cycles must be an integer >= 1, not {cycles!r}")
        self.cycles = cycles
        self.debouncer = Debouncer(cycles=debounce_cycles)
        #: cycles since the last reset request, up to ``cycles`` (a property's view)
        self.count = Signal(range(cycles + 1))
        super().__init__({"locked": In(1), "button": In(1), "rst": Out(1)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.debouncer = button = self.debouncer
        locked = Signal()
        m.submodules.lock_sync = FFSynchronizer(self.locked, locked, stages=2)
        m.d.comb += button.button.eq(self.button)
        count = self.count
        with m.If(button.pressed | ~locked):
            m.d.sync += count.eq(0)
        with m.Elif(count < self.cycles):
            m.d.sync += count.eq(count + 1)
        m.d.comb += self.rst.eq(count < self.cycles)
        return m


#: The ECP5 PLL's ranges (MHz): phase detector input, VCO; its dividers' ranges.
ECP5_PFD_MHZ, ECP5_VCO_MHZ = (3.125, 400.0), (400.0, 800.0)
ECP5_CLKI_DIV, ECP5_CLKFB_DIV, ECP5_CLKOP_DIV = range(1, 129), range(1, 81), range(1, 129)


def pll_dividers(in_hz, out_hz):
    """The ECP5 ``EHXPLLL``'s dividers that make exactly ``out_hz`` from ``in_hz``
    (feedback from CLKOP: out = in / CLKI_DIV * CLKFB_DIV, VCO = out * CLKOP_DIV), the
    VCO nearest the middle of its range: ``(clki_div, clkfb_div, clkop_div)``.
    MbaError when there are none."""
    best = None
    for clki in ECP5_CLKI_DIV:
        pfd = in_hz / clki / 1e6
        if not ECP5_PFD_MHZ[0] <= pfd <= ECP5_PFD_MHZ[1]:
            continue
        clkfb, rem = divmod(out_hz * clki, in_hz)
        if rem or clkfb not in ECP5_CLKFB_DIV:
            continue
        for clkop in ECP5_CLKOP_DIV:
            vco = out_hz * clkop / 1e6
            if ECP5_VCO_MHZ[0] <= vco <= ECP5_VCO_MHZ[1]:
                score = abs(vco - sum(ECP5_VCO_MHZ) / 2)
                if best is None or score < best[0]:
                    best = (score, (clki, clkfb, clkop))
    if best is None:
        raise MbaError(f"the ECP5 PLL cannot make {out_hz / 1e6:g} MHz from "
                       f"{in_hz / 1e6:g} MHz exactly: choose a clock such as 50, 75, 100 "
                       f"or 125 MHz")
    return best[1]


class ECP5ClockReset(Elaboratable):
    """The ``sync`` clock and reset of an ECP5 board (the ULX3S): an ``EHXPLLL`` makes
    the design clock from the board's oscillator, and a :class:`BoardReset` (in the
    reset-less ``por`` domain of the same clock) its reset from the PLL's lock and the
    user's reset button. The domains are the parent's: it drives their clock and reset.

    Lattice's own default domain is reset-less (the global set/reset initialises every
    flip-flop), which leaves the neuron table's gated read register with an initial
    value and no reset, a register yosys cannot fold into the ECP5's block RAM; with a
    reset, the top has the same kind of ``sync`` domain as on the other boards.

    Parameters
    ----------
    clock_hz : int
        The design clock (:func:`pll_dividers` must find it).
    button : str
        The platform's resource of the reset button (index 0).
    debounce_cycles : int
        Cycles the button must hold still (:class:`Debouncer`).
    """

    def __init__(self, *, clock_hz, button="button_fire", debounce_cycles=1 << 20):
        self.clock_hz = clock_hz
        self.button = button
        self.debounce_cycles = debounce_cycles

    def elaborate(self, platform):
        m = Module()
        in_hz = platform.default_clk_frequency
        clki, clkfb, clkop = pll_dividers(int(in_hz), self.clock_hz)
        osc = platform.request(platform.default_clk, dir="-")
        m.submodules.osc_buf = osc_buf = io.Buffer("i", osc)
        button = platform.request(self.button, 0, dir="-")
        m.submodules.button_buf = button_buf = io.Buffer("i", button)
        clk, locked = Signal(), Signal()
        m.submodules.pll = Instance(
            "EHXPLLL",
            a_FREQUENCY_PIN_CLKI=f"{in_hz / 1e6:g}",
            a_FREQUENCY_PIN_CLKOP=f"{self.clock_hz / 1e6:g}",
            p_PLLRST_ENA="DISABLED", p_INTFB_WAKE="DISABLED", p_STDBY_ENABLE="DISABLED",
            p_DPHASE_SOURCE="DISABLED", p_OUTDIVIDER_MUXA="DIVA", p_FEEDBK_PATH="CLKOP",
            p_CLKI_DIV=clki, p_CLKFB_DIV=clkfb, p_CLKOP_DIV=clkop,
            p_CLKOP_ENABLE="ENABLED", p_CLKOP_CPHASE=(clkop - 1) // 2, p_CLKOP_FPHASE=0,
            i_CLKI=osc_buf.i, i_CLKFB=clk, i_RST=0, i_STDBY=0, i_PHASESEL0=0,
            i_PHASESEL1=0, i_PHASEDIR=1, i_PHASESTEP=1, i_PHASELOADREG=1,
            i_PLLWAKESYNC=0, i_ENCLKOP=0, o_CLKOP=clk, o_LOCK=locked)
        m.submodules.reset = reset = DomainRenamer("por")(
            BoardReset(debounce_cycles=self.debounce_cycles))
        m.d.comb += [ClockSignal("sync").eq(clk), ClockSignal("por").eq(clk),
                     reset.locked.eq(locked), reset.button.eq(button_buf.i),
                     ResetSignal("sync").eq(reset.rst)]
        return m


def design_clock_hz(platform, clock_hz=None):
    """The board top's design clock on ``platform``, Hz: ``clock_hz`` or
    :data:`~hdl.contract.bridge.ECP5_CLOCK_HZ` from the PLL of an ECP5 board (one
    without a reset pin), MbaError if the PLL cannot make it; the oscillator's on the
    others, which take no other."""
    if platform.default_rst is None:
        hz = clock_hz or ECP5_CLOCK_HZ
        pll_dividers(int(platform.default_clk_frequency), hz)
        return hz
    if clock_hz not in (None, int(platform.default_clk_frequency)):
        raise MbaError(f"platform {type(platform).__name__} runs on its "
                       f"{platform.default_clk_frequency / 1e6:g} MHz oscillator: a PLL "
                       f"clock is for the ECP5 boards")
    return platform.default_clk_frequency


class BoardTop(Elaboratable):
    """The board top: :class:`BridgeTop` on a platform's ``uart`` 0 and ``led`` pins.
    On a platform with a reset pin, its default clock and reset (Amaranth's ``sync``
    domain); on one without (the ECP5 boards), :class:`ECP5ClockReset`'s PLL clock and
    reset, in domains defined here.

    Parameters
    ----------
    decoders, learning
        As for :class:`~.coprocessor.Coprocessor`.
    baud : int
        UART bit rate.
    clock_hz : int, optional
        The PLL's design clock on an ECP5 board (default :data:`ECP5_CLOCK_HZ`); the
        other platforms run on their oscillator and take none.
    """

    def __init__(self, *, decoders=None, learning=None, baud=DEFAULT_BAUD, clock_hz=None):
        if clock_hz is not None and (not isinstance(clock_hz, int) or isinstance(clock_hz, bool)
                                     or clock_hz <= 0):
            raise TypeError(f"clock_hz must be a positive integer, not {clock_hz!r}")
        self.decoders = decoders
        self.learning = learning
        self.baud = baud
        self.clock_hz = clock_hz

    def elaborate(self, platform):
        m = Module()
        freq = design_clock_hz(platform, self.clock_hz)
        if platform.default_rst is None:
            m.domains.sync = ClockDomain("sync")
            m.domains.por = ClockDomain("por", reset_less=True)
            m.submodules.clock_reset = ECP5ClockReset(clock_hz=freq)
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
        uart = platform.request("uart", 0, dir="-")
        m.submodules.uart_rx = rx = io.Buffer("i", uart.rx)
        m.submodules.uart_tx = tx = io.Buffer("o", uart.tx)
        m.submodules.top = top = BridgeTop(divisor=divisor, decoders=self.decoders,
                                           learning=self.learning, leds=len(leds))
        m.d.comb += [top.rx.eq(rx.i), tx.o.eq(top.tx)]
        m.d.comb += [led.o.eq(top.led[i]) for i, led in enumerate(leds)]
        return m
