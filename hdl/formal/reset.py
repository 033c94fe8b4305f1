"""Properties of the board's power-on reset (:class:`~hdl.rtl.board.ResetRelease`, the
counter of :class:`~hdl.rtl.board.PowerOnReset`)."""

from amaranth import *
from amaranth.hdl import Assert, Cover
from amaranth.lib import wiring

from ..rtl.board import ResetRelease

__all__ = ["ResetReleaseProperties"]


class ResetReleaseProperties(wiring.Component):
    """The reset counter in a reset-less domain, every register at its configuration
    value (0) in the first cycle, as on the FPGA.

    Asserted: the reset is high in cycles 0 to ``cycles - 1`` and low in every cycle
    after (the harness counts the cycles itself, saturating). Covered: the cycle the
    reset falls, and a cycle ``cycles`` later with it still low.
    """

    def __init__(self, *, cycles=16):
        self.cycles = cycles
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        n = self.cycles
        m.domains.por = ClockDomain("por", reset_less=True)
        m.d.comb += ClockSignal("por").eq(ClockSignal())
        m.submodules.dut = dut = DomainRenamer("por")(ResetRelease(cycles=n))
        age = Signal(range(2 * n + 2))            # cycles since configuration, saturating
        with m.If(age < 2 * n + 1):
            m.d.por += age.eq(age + 1)
        m.d.comb += Assert(dut.rst == (age < n))
        was = Signal(init=1)
        fell = Signal()
        m.d.por += was.eq(dut.rst)
        with m.If(was & ~dut.rst):
            m.d.por += fell.eq(1)
        m.d.comb += [Cover(was & ~dut.rst), Cover(fell & (age == 2 * n) & ~dut.rst)]
        return m
