"""Control unit (Fig. 4): the FSM that sequences one decode, with its counter.

Phases and their cycles (``docs/arm-decoder.md``, "Timing"; the latencies are the
contract's, :mod:`hdl.contract.params`):

======== ==================== ================================================
phase    cycles               work
======== ==================== ================================================
CLEAR    N/L                  zero every neuron (after reset, and on CTRL.CLEAR)
IDLE     -                    bus access to the table and registers
NORM     NORM_CYCLES (2)      x - offset, then the product
SCAN     R + SCAN_LATENCY     k = 0..R-1: read word k of every bank; word k is
                              tracked in cycle k + SCAN_LATENCY (R = ``rows``:
                              the words per bank that can hold a neuron in use,
                              ceil(H/L))
DECIDE   1                    create, or choose what to update and whether to
                              prune; read the first neuron to update
UPDATE   u + UPDATE_LATENCY - 1  read the neurons to update, one a cycle; each is
                              written back UPDATE_LATENCY cycles after its read
======== ==================== ================================================

A decode takes NORM_CYCLES + R + SCAN_LATENCY + 1 cycles, plus u + UPDATE_LATENCY - 1
when u > 0 neurons are updated (u = 0 when one is created): the scan stops at the
high-water mark H (:func:`hdl.contract.model.decode_cycles`).
"""

import enum

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.model import pipeline_cycles
from ..contract.params import NORM_CYCLES, SCAN_LATENCY, UPDATE_LATENCY

__all__ = ["Phase", "ControlUnit", "counter_bits"]


class Phase(enum.IntEnum):
    CLEAR = 0
    IDLE = 1
    NORM = 2
    SCAN = 3
    DECIDE = 4
    UPDATE = 5


def counter_bits(depth, index_bits):
    """Bits of the phase counter k: CLEAR counts to N/L - 1, SCAN to R + SCAN_LATENCY - 1,
    UPDATE to u + UPDATE_LATENCY - 2 (R <= N/L, u <= N <= 2**index_bits)."""
    return max((depth + SCAN_LATENCY).bit_length(),
               ((1 << index_bits) + UPDATE_LATENCY).bit_length())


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
        The last SCAN cycle (k = R + SCAN_LATENCY - 1): the last word is tracked.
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
    ends : Out(1)
        The last cycle of a decode or a clear: IDLE follows.
    cycles : Out(cycle_bits)
        Cycles of the current decode so far, counting this one (wide enough for the
        longest decode; the CYCLES register zero-extends it).
    """

    def __init__(self, *, depth, index_bits):
        if not isinstance(depth, int) or depth < 2:
            raise TypeError(f"depth must be an integer >= 2, not {depth!r}")
        self.depth = depth
        self.kw = counter_bits(depth, index_bits)
        # The longest decode: R = depth and one UPDATE per neuron (at most
        # depth * lanes <= 2 ** index_bits of them).
        self.cycle_bits = pipeline_cycles(depth, 1 << index_bits).bit_length()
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
            "ends": Out(1),
            "cycles": Out(self.cycle_bits),
        })
        #: UPDATE's last k, u + UPDATE_LATENCY - 2 (set in DECIDE; the formal
        #: harnesses state its bound).
        self.last = Signal(self.kw, name="last")

    def elaborate(self, platform):
        m = Module()
        D = self.depth
        phase, k = self.phase, self.k
        k_inc = Signal.like(k)
        m.d.comb += k_inc.eq(k + 1)
        # Counts the cycles of a decode, this one included: 1 in NORM.
        count = self.cycles
        clear_last = Signal()     # CLEAR's last word
        m.d.comb += [clear_last.eq(k == D - 1),
                     self.busy.eq(phase != Phase.IDLE),
                     self.ends.eq(self.finish | ((phase == Phase.CLEAR) & clear_last))]
        with m.If((phase != Phase.IDLE) & (phase != Phase.CLEAR)):
            m.d.sync += count.eq(count + 1)

        # k == R + SCAN_LATENCY - 1 in SCAN, from a compare registered one cycle ahead
        # (k steps by one in SCAN, from 0; NORM's k is below SCAN_LATENCY - 2).
        m.d.sync += self.scan_end.eq(k == self.rows + (SCAN_LATENCY - 2))
        # UPDATE ends at k == u + UPDATE_LATENCY - 2 (set in DECIDE).
        last = self.last

        with m.Switch(phase):
            with m.Case(Phase.CLEAR):
                m.d.sync += k.eq(k_inc)
                with m.If(clear_last):
                    m.d.sync += [phase.eq(Phase.IDLE), k.eq(0)]
            with m.Case(Phase.IDLE):
                with m.If(self.clear):
                    m.d.sync += [phase.eq(Phase.CLEAR), k.eq(0)]
                with m.Elif(self.start):
                    m.d.sync += [phase.eq(Phase.NORM), k.eq(0), count.eq(1)]
            with m.Case(Phase.NORM):
                m.d.sync += k.eq(k_inc)
                with m.If(k == NORM_CYCLES - 1):
                    m.d.sync += [phase.eq(Phase.SCAN), k.eq(0)]
            with m.Case(Phase.SCAN):
                m.d.sync += k.eq(k_inc)
                with m.If(self.scan_end):
                    m.d.sync += [phase.eq(Phase.DECIDE), k.eq(0)]
            with m.Case(Phase.DECIDE):
                with m.If(self.create):
                    m.d.comb += self.finish.eq(1)
                    m.d.sync += phase.eq(Phase.IDLE)
                with m.Else():
                    m.d.sync += [phase.eq(Phase.UPDATE), k.eq(0),
                                 last.eq(self.updates + (UPDATE_LATENCY - 2))]
            with m.Case(Phase.UPDATE):
                m.d.sync += k.eq(k_inc)
                with m.If(k == last):
                    m.d.comb += self.finish.eq(1)
                    m.d.sync += [phase.eq(Phase.IDLE), k.eq(0)]
        return m
