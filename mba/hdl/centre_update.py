"""Weight (centre) update unit, eq. (1): C_j <- C_j + alpha * T_j * (S - C_j).

In fixed point (``docs/arm-decoder.md``, "Eq. (1)"), per coordinate i:

    C'_ji = clamp(C_ji + floor(T_j * (S_i - C_ji) / 2**(cw + a)), 0, 2**cw - 1)

with alpha = 2**-a. The n products are formed by the decoder's shared multipliers:
this unit presents the operands and takes the products back.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["CentreUpdate"]


class CentreUpdate(wiring.Component):
    """Combinational eq. (1) for one neuron of ``dims`` coordinates.

    Parameters
    ----------
    dims : int
    cw : int
        Bits of a coordinate.
    tw : int
        Bits of a threshold.

    Attributes
    ----------
    s, c : In(unsigned(cw)) arrays
        Input (with the centre's fraction bits) and the neuron's centre.
    t : In(unsigned(tw))
        The neuron's threshold before eq. (2).
    alpha_shift : In(4)
    mul_a : Out(signed(cw + 1)) array
        ``S_i - C_ji``.
    mul_b : Out(signed(tw + 1)) array
        ``T_j``.
    product : In(signed) array
        ``mul_a * mul_b`` from the shared multipliers.
    c_new : Out(unsigned(cw)) array
    """

    def __init__(self, *, dims, cw, tw):
        for name, v in (("dims", dims), ("cw", cw), ("tw", tw)):
            if not isinstance(v, int) or v < 1:
                raise TypeError(f"{name} must be a positive integer, not {v!r}")
        self.dims, self.cw, self.tw = dims, cw, tw
        super().__init__({
            "s": In(unsigned(cw)).array(dims),
            "c": In(unsigned(cw)).array(dims),
            "t": In(unsigned(tw)),
            "alpha_shift": In(4),
            "mul_a": Out(signed(cw + 1)).array(dims),
            "mul_b": Out(signed(tw + 1)).array(dims),
            "product": In(signed(cw + tw + 2)).array(dims),
            "c_new": Out(unsigned(cw)).array(dims),
        })

    def elaborate(self, platform):
        m = Module()
        cw = self.cw
        top = (1 << cw) - 1
        for i in range(self.dims):
            m.d.comb += [
                self.mul_a[i].eq(self.s[i] - self.c[i]),
                self.mul_b[i].eq(self.t),
            ]
            step = Signal(signed(cw + self.tw + 2 - cw), name=f"step{i}")
            m.d.comb += step.eq((self.product[i] >> cw) >> self.alpha_shift)
            v = Signal(signed(len(step) + 1), name=f"v{i}")
            m.d.comb += v.eq(self.c[i] + step)
            with m.If(v < 0):
                m.d.comb += self.c_new[i].eq(0)
            with m.Elif(v > top):
                m.d.comb += self.c_new[i].eq(top)
            with m.Else():
                m.d.comb += self.c_new[i].eq(v)
        return m
