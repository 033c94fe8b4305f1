"""Control unit (Fig. 4): the FSM that sequences one decode, with its counter.

Phases and their cycles (``docs/arm-decoder.md``, "Timing"):

======== ============== =====================================================
phase    cycles         work
======== ============== =====================================================
CLEAR    N/L            zero every neuron (after reset, and on CTRL.CLEAR)
IDLE     -              bus access to the table and registers
NORM     1              normalise S; read word 0 of every bank
SCAN     R + 1          k = 1..R+1: read word k, distance of word k-1,
                        track word k-2 (R = ``rows``: the words per bank that
                        can hold a neuron in use, ceil(H/L))
DECIDE   1              create, or choose what to update and whether to prune
UPDATE   u              k = 0..u-1: write back updated neuron k, read k+1
======== ============== =====================================================

A decode takes R + 3 + u cycles, u = neurons updated (0 when one is created): the scan
stops at the high-water mark H (``docs/arm-decoder.md``, "Timing").
"""

import enum

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["Phase", "ControlUnit"]


class Phase(enum.IntEnum):
    CLEAR = 0
    IDLE = 1
    NORM = 2
    SCAN = 3
    DECIDE = 4
    UPDATE = 5


class ControlUnit(wiring.Component):
    """The decode FSM.

    Parameters
    ----------
    depth : int
        Words per memory bank, N/L.
    index_bits : int
        Bits of a neuron index.

    Attributes
    ----------
    start, clear : In(1)
        Begin a decode or a clear (sampled in IDLE; CLEAR wins).
    rows : In(range(depth + 1))
        Words per bank that SCAN reads, ceil(H/L) (held by the neuron unit).
    scan_end : Out(1)
        The last SCAN cycle (k = R + 1): no word left to read.
    create : In(1)
        In DECIDE: the decode creates a neuron and ends.
    updates : In(index_bits + 1)
        In DECIDE: neurons to update, at least 1 when ``create`` is 0.
    phase : Out(3)
    k : Out
        The phase's counter.
    busy : Out(1)
    finish : Out(1)
        The last cycle of a decode.
    cycles : Out(cycle_bits)
        Cycles of the current decode so far, counting this one (wide enough for the
        longest decode; the CYCLES register zero-extends it).
    """

    def __init__(self, *, depth, index_bits):
        if not isinstance(depth, int) or depth < 2:
            raise TypeError(f"depth must be an integer >= 2, not {depth!r}")
        self.depth = depth
        self.kw = max((depth + 1).bit_length(), index_bits + 1)
        # The longest decode (R = depth): NORM, SCAN (depth + 1), DECIDE and one UPDATE cycle per
        # neuron (at most depth * lanes < 2 ** index_bits + 1 of them).
        self.cycle_bits = (depth + 3 + (1 << index_bits)).bit_length()
        super().__init__({
            "start": In(1),
            "clear": In(1),
            "rows": In(range(depth + 1)),
            "create": In(1),
            "updates": In(index_bits + 1),
            "phase": Out(3, init=Phase.CLEAR),
            "k": Out(self.kw),
            "scan_end": Out(1),
            "busy": Out(1),
            "finish": Out(1),
            "cycles": Out(self.cycle_bits),
        })

    def elaborate(self, platform):
        m = Module()
        D = self.depth
        phase, k = self.phase, self.k
        n_upd = Signal.like(self.updates)
        k_inc = Signal.like(k)
        m.d.comb += k_inc.eq(k + 1)
        # Counts the cycles of a decode, this one included: 1 in NORM.
        count = self.cycles
        m.d.comb += self.busy.eq(phase != Phase.IDLE)
        with m.If((phase != Phase.IDLE) & (phase != Phase.CLEAR)):
            m.d.sync += count.eq(count + 1)

        # k == R + 1 in SCAN, from a compare registered one cycle ahead (k = 0 in NORM).
        m.d.sync += self.scan_end.eq(k == self.rows)

        with m.Switch(phase):
            with m.Case(Phase.CLEAR):
                m.d.sync += k.eq(k_inc)
                with m.If(k == D - 1):
                    m.d.sync += [phase.eq(Phase.IDLE), k.eq(0)]
            with m.Case(Phase.IDLE):
                with m.If(self.clear):
                    m.d.sync += [phase.eq(Phase.CLEAR), k.eq(0)]
                with m.Elif(self.start):
                    m.d.sync += [phase.eq(Phase.NORM), k.eq(0), count.eq(1)]
            with m.Case(Phase.NORM):
                m.d.sync += [phase.eq(Phase.SCAN), k.eq(1)]
            with m.Case(Phase.SCAN):
                m.d.sync += k.eq(k_inc)
                with m.If(self.scan_end):
                    m.d.sync += [phase.eq(Phase.DECIDE), k.eq(0)]
            with m.Case(Phase.DECIDE):
                with m.If(self.create):
                    m.d.comb += self.finish.eq(1)
                    m.d.sync += phase.eq(Phase.IDLE)
                with m.Else():
                    m.d.sync += [phase.eq(Phase.UPDATE), k.eq(0), n_upd.eq(self.updates)]
            with m.Case(Phase.UPDATE):
                m.d.sync += k.eq(k_inc)
                with m.If(k_inc == n_upd):
                    m.d.comb += self.finish.eq(1)
                    m.d.sync += [phase.eq(Phase.IDLE), k.eq(0)]
        return m
