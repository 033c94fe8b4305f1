"""Critical value (threshold) and pruning-rate update unit: eqs. (2), (3) and step 5.

All three are one operation, a decay toward a floor by a power-of-two rate:

    x' = x - floor((x - floor_value) / 2**k)

eq. (2): x = T_j, floor T_min, k = gamma shift; eq. (3): x = T_ini, same floor and
rate; step 5: x = Pr_j, floor Pr_min, k = eta shift.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..decoder.params import PR_BITS

__all__ = ["ThresholdUpdate", "decay"]


def decay(m, x, floor_value, shift, name):
    """Add to ``m`` the decay of unsigned ``x`` toward ``floor_value``; return x'."""
    w = max(len(x), len(floor_value))
    diff = Signal(signed(w + 1), name=f"{name}_diff")
    out = Signal(unsigned(w), name=f"{name}_new")
    m.d.comb += [
        diff.eq(x - floor_value),
        out.eq(x - (diff >> shift)),
    ]
    return out


class ThresholdUpdate(wiring.Component):
    """Combinational eq. (2) and the Pr decay of step 5 for one neuron.

    Parameters
    ----------
    tw : int
        Bits of a threshold.

    Attributes
    ----------
    t, t_min : In(unsigned(tw))
    gamma_shift : In(4)
    pr, pr_min : In(unsigned(16))
    eta_shift : In(4)
    pr_decay : In(1)
        Step 5 applies: several neurons are active.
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
            "gamma_shift": In(4),
            "pr": In(unsigned(PR_BITS)),
            "pr_min": In(unsigned(PR_BITS)),
            "eta_shift": In(4),
            "pr_decay": In(1),
            "t_new": Out(unsigned(tw)),
            "pr_new": Out(unsigned(PR_BITS)),
        })

    def elaborate(self, platform):
        m = Module()
        t_new = decay(m, self.t, self.t_min, self.gamma_shift, "t")
        pr_new = decay(m, self.pr, self.pr_min, self.eta_shift, "pr")
        m.d.comb += [
            self.t_new.eq(t_new),
            self.pr_new.eq(Mux(self.pr_decay, pr_new, self.pr)),
        ]
        return m
