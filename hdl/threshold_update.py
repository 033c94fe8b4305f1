"""Critical value (threshold) and pruning-rate update unit: eqs. (2), (3) and step 5.

All three are one operation, a decay toward a floor by a power-of-two rate:

    x' = x - floor((x - floor_value) / 2**k)

eq. (2): x = T_j, floor T_min, k = gamma shift; eq. (3): x = T_ini, same floor and
rate; step 5: x = Pr_j, floor Pr_min, k = eta shift.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from .contract.params import PR_BITS, SHIFT_BITS

__all__ = ["ThresholdUpdate", "decay", "shift_right"]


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


def decay(m, x, floor_value, shift, name):
    """Add to ``m`` the decay of unsigned ``x`` toward ``floor_value``; return x'.

    x' = x - floor((x - floor_value) / 2**shift) lies between x and floor_value, so
    it is computed modulo 2**w (w the wider of the two inputs).
    """
    w = max(len(x), len(floor_value))
    diff = Signal(signed(w + 1), name=f"{name}_diff")
    out = Signal(unsigned(w), name=f"{name}_new")
    m.d.comb += [
        diff.eq(x - floor_value),
        out.eq(x - shift_right(m, diff, shift, name)[:w]),
    ]
    return out


class ThresholdUpdate(wiring.Component):
    """Combinational eq. (2) and the Pr decay of step 5 for one neuron (and eq. (3),
    when the neuron unit presents T_ini as ``t``).

    A *hold* input makes its output equal its input: the decay's floor is then the
    input itself, so that x - floor((x - x) / 2**k) = x. The neuron unit uses this
    (and zero or constant inputs) to produce the created and the zeroed memory words
    through the same datapath, with no multiplexer after it.

    Parameters
    ----------
    tw : int
        Bits of a threshold.

    Attributes
    ----------
    t, t_min : In(unsigned(tw))
    gamma_shift : In(SHIFT_BITS)
    t_hold : In(1)
        ``t_new`` = ``t``.
    pr, pr_min : In(unsigned(16))
    eta_shift : In(SHIFT_BITS)
    pr_hold : In(1)
        ``pr_new`` = ``pr`` (step 5 does not apply: fewer than two neurons active).
    t_new : Out(unsigned(tw))
    pr_new : Out(unsigned(16))
    """

    def __init__(self, *, tw):
        if not isinstance(tw, int) or tw < 1:
            raise TypeError(f"tw must be a positive integer, not {tw!r}")
        self.tw = tw
        super().__init__({
            "t": In(unsigned(tw)),
            "t_min": In(unsigned(tw)),
            "gamma_shift": In(SHIFT_BITS),
            "t_hold": In(1),
            "pr": In(unsigned(PR_BITS)),
            "pr_min": In(unsigned(PR_BITS)),
            "eta_shift": In(SHIFT_BITS),
            "pr_hold": In(1),
            "t_new": Out(unsigned(tw)),
            "pr_new": Out(unsigned(PR_BITS)),
        })

    def elaborate(self, platform):
        m = Module()
        t_floor = Signal.like(self.t_min)
        pr_floor = Signal.like(self.pr_min)
        m.d.comb += [
            t_floor.eq(Mux(self.t_hold, self.t, self.t_min)),
            pr_floor.eq(Mux(self.pr_hold, self.pr, self.pr_min)),
        ]
        t_new = decay(m, self.t, t_floor, self.gamma_shift, "t")
        pr_new = decay(m, self.pr, pr_floor, self.eta_shift, "pr")
        m.d.comb += [self.t_new.eq(t_new), self.pr_new.eq(pr_new)]
        return m
