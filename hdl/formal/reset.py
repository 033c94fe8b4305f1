"""Properties of the board's reset (:class:`~hdl.rtl.board.BoardReset`, the reset that
:class:`~hdl.rtl.board.ECP5ClockReset` makes from the PLL's lock and the user button)."""

from amaranth import *
from amaranth.hdl import Assert, Cover
from amaranth.lib import wiring
from amaranth.lib.wiring import In

from ..rtl.board import BoardReset

__all__ = ["BoardResetProperties"]


class BoardResetProperties(wiring.Component):
    """The board's reset in a reset-less domain, every register at its configuration
    value (0) in the first cycle, as on the FPGA; the PLL's lock and the button's pin
    free in every cycle.

    The harness sees each pin as the DUT's two-flip-flop synchronisers do (two cycles
    late, 0 from configuration) and counts, saturating: the cycles since the lock was
    last seen low (``since_unlock``, the configuration counting as an unlock) and since
    the debounced button was last pressed (``since_press``), and the run of cycles the
    seen button has held its level. Asserted, in every cycle:

    - the reset is low exactly when ``since_unlock > cycles`` and ``since_press >
      cycles`` (held from configuration, while unlocked, while pressed, and ``cycles``
      cycles more), and high in the first ``cycles + 2`` cycles;
    - the debounced button takes the seen level the cycle after it has held it for
      ``debounce_cycles`` cycles, and changes at no other time (a shorter bounce is
      never seen).

    Covered: the reset falling after configuration, after an unlock, after a press; a
    bounce of ``debounce_cycles - 1`` cycles, unseen.
    """

    def __init__(self, *, cycles=4, debounce_cycles=4):
        self.cycles = cycles
        self.debounce = debounce_cycles
        super().__init__({"locked": In(1), "button": In(1)})

    def elaborate(self, platform):
        m = Module()
        n, d = self.cycles, self.debounce
        m.domains.por = ClockDomain("por", reset_less=True)
        m.d.comb += ClockSignal("por").eq(ClockSignal())
        m.submodules.dut = dut = DomainRenamer("por")(
            BoardReset(cycles=n, debounce_cycles=d))
        m.d.comb += [dut.locked.eq(self.locked), dut.button.eq(self.button)]
        pressed = dut.debouncer.pressed

        def seen(pin):
            """``pin`` two cycles late, 0 from configuration."""
            stages = Signal(2)
            m.d.por += stages.eq(Cat(stages[1], pin))
            return stages[0]

        def since(event, *, init):
            """Cycles since ``event`` was last high (1 in the cycle after), saturating."""
            count = Signal(range(n + 2), init=init)
            with m.If(event):
                m.d.por += count.eq(1)
            with m.Elif(count <= n):
                m.d.por += count.eq(count + 1)
            return count

        def held(level):
            """Cycles ``level`` has been high, this one included, up to ``d``; and the
            same of the cycle before."""
            run, before = Signal(range(d + 1)), Signal(range(d + 1))
            m.d.comb += run.eq(Mux(level, Mux(before < d, before + 1, d), 0))
            m.d.por += before.eq(run)
            return before

        age = Signal(range(n + 3))
        with m.If(age < n + 2):
            m.d.por += age.eq(age + 1)
        lock_seen = seen(self.locked)
        since_unlock = since(~lock_seen, init=1)
        since_press = since(pressed, init=n + 1)
        m.d.comb += [Assert(dut.rst == ~((since_unlock > n) & (since_press > n))),
                     Assert((age >= n + 2) | dut.rst),
                     # invariants: the configuration's unlock is the last one seen
                     Assert((age > 1) | ~lock_seen),
                     Assert((age < 2) | (age >= n + 2) | (since_unlock < age))]

        button = seen(self.button)
        high_before, low_before = held(button), held(~button)
        was = Signal()
        m.d.por += was.eq(pressed)
        m.d.comb += Assert(pressed == Mux(high_before >= d, 1, Mux(low_before >= d, 0, was)))
        # the invariants that make the proof one of any depth: the counters are the runs
        m.d.comb += [Assert(dut.debouncer.count == Mux(pressed, low_before, high_before)),
                     Assert(dut.count == Mux((since_unlock > n) & (since_press > n), n,
                                             Mux(since_unlock < since_press, since_unlock,
                                                 since_press) - 1))]

        rst_was, released_once = Signal(init=1), Signal()
        m.d.por += rst_was.eq(dut.rst)
        falls = rst_was & ~dut.rst
        with m.If(falls):
            m.d.por += released_once.eq(1)
        pressed_last = Signal()          # the last reset request was the button's
        with m.If(since_press == 1):
            m.d.por += pressed_last.eq(1)
        with m.Elif(since_unlock == 1):
            m.d.por += pressed_last.eq(0)
        m.d.comb += [
            Cover(falls & ~released_once & (age == n + 2)),
            Cover(falls & released_once & ~pressed_last),
            Cover(falls & released_once & pressed_last),
            Cover((high_before == d - 1) & ~button & ~was & ~pressed),
        ]
        return m
