"""Critical value (threshold) and pruning-rate update unit: eqs. (2), (3) and step 5.

All three are one operation, a decay toward a floor by a power-of-two rate:

    x' = x - floor((x - floor_value) / 2**k)

eq. (2): x = T_j, floor T_min, k = gamma shift; eq. (3): x = T_ini, same floor and
rate; step 5: x = Pr_j, floor Pr_min, k = eta shift.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.params import PR_BITS, SHIFT_BITS

__all__ = ["ThresholdUpdate", "decay", "delay", "shift_right"]


def shift_right(m, value, shift, name):
    """Add to ``m`` the arithmetic (signed) or logical shift of ``value`` right by the
    unsigned ``shift``; return it, as wide as ``value``.

    A logarithmic shifter with the widest stage first: the sign fill then reaches
    the upper bits early and the later stages are narrower (fewer LUTs than the
    order that yosys picks for ``>>``).
    """
    v = value
    for i in reversed(range(len(shift))):
        stage = Signal(value.shape(), name=f"{name}_sr{i}")
        m.d.comb += stage.eq(Mux(shift[i], v >> (1 << i), v))
        v = stage
    return v


def delay(m, value, cycles, name):
    """Add to ``m`` ``cycles`` registers after ``value``; return the last (``value``
    itself for 0)."""
    for d in range(cycles):
        nxt = Signal.like(value, name=f"{name}_d{d + 1}")
        m.d.sync += nxt.eq(value)
        value = nxt
    return value


def decay(m, x, floor_value, shift, name):
    """Add to ``m`` the decay of unsigned ``x`` toward ``floor_value`` in a pipeline of
    three stages (difference, shift, subtraction, each registered); return x' of the
    inputs of three cycles before.

    x' = x - floor((x - floor_value) / 2**shift) lies between x and floor_value, so
    it is computed modulo 2**w (w the wider of the two inputs).
    """
    w = max(len(x), len(floor_value))
    diff = Signal(signed(w + 1), name=f"{name}_diff")
    part = Signal(w, name=f"{name}_part")
    out = Signal(unsigned(w), name=f"{name}_new")
    m.d.sync += [
        diff.eq(x - floor_value),
        part.eq(shift_right(m, diff, delay(m, shift, 1, f"{name}_shift"), name)[:w]),
        out.eq(delay(m, x, 2, f"{name}_x") - part),
    ]
    return out


class ThresholdUpdate(wiring.Component):
    """Eq. (2) and the Pr decay of step 5 for one neuron (and eq. (3), when the neuron
    unit presents T_ini as ``t``), in a pipeline of three stages: ``t_new`` and
    ``pr_new`` are those of the inputs of three cycles before.

    A *hold* input makes the output equal the input: the decay's floor is then the
    input itself, so that x - floor((x - x) / 2**k) = x.

    Parameters
    ----------
    tw : int
        Bits of a threshold.

    Attributes
    ----------
    t, t_min : In(unsigned(tw))
    gamma_shift : In(SHIFT_BITS)
    pr, pr_min : In(unsigned(16))
    eta_shift : In(SHIFT_BITS)
    pr_hold : In(1)
        ``pr_new`` = ``pr`` (step 5 does not apply: fewer than two neurons active).
    t_new : Out(unsigned(tw))
        Registered.
    pr_new : Out(unsigned(16))
        Registered.
    """

    #: Cycles from the inputs to their ``t_new`` and ``pr_new``.
    latency = 3

    def __init__(self, *, tw):
        if not isinstance(tw, int) or tw < 1:
            raise TypeError(f"tw must be a positive integer, not {tw!r}")
        self.tw = tw
        super().__init__({
            "t": In(unsigned(tw)),
            "t_min": In(unsigned(tw)),
            "gamma_shift": In(SHIFT_BITS),
            "pr": In(unsigned(PR_BITS)),
            "pr_min": In(unsigned(PR_BITS)),
            "eta_shift": In(SHIFT_BITS),
            "pr_hold": In(1),
            "t_new": Out(unsigned(tw)),
            "pr_new": Out(unsigned(PR_BITS)),
        })

    def elaborate(self, platform):
        m = Module()
        pr_floor = Signal.like(self.pr_min)
        m.d.comb += pr_floor.eq(Mux(self.pr_hold, self.pr, self.pr_min))
        t_new = decay(m, self.t, self.t_min, self.gamma_shift, "t")
        pr_new = decay(m, self.pr, pr_floor, self.eta_shift, "pr")
        m.d.comb += [self.t_new.eq(t_new), self.pr_new.eq(pr_new)]
        return m
