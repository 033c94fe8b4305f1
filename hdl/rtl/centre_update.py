"""Weight (centre) update unit, eq. (1): C_j <- C_j + alpha * T_j * (S - C_j).

In fixed point (``docs/arm-decoder.md``, "Eq. (1)"), per coordinate i:

    C'_ji = clamp(C_ji + floor(T_j * (S_i - C_ji) / 2**(cw + a)), 0, 2**cw - 1)

with alpha = 2**-a. The n products are formed by the decoder's shared multipliers:
this unit presents the operands and takes the products back.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.params import MUL_LATENCY, SHIFT_BITS
from .threshold_update import delay, shift_right

__all__ = ["CentreUpdate"]


class CentreUpdate(wiring.Component):
    """Eq. (1) for one neuron of ``dims`` coordinates, in a pipeline: ``c_new`` is the
    update of the ``s``, ``c`` and ``t`` of ``latency`` cycles before. The operands go
    out in the inputs' cycle; the shared multipliers return their products
    ``MUL_LATENCY`` cycles later; the rate shift is registered, then C + step and the
    saturation give ``c_new``.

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
    alpha_shift : In(SHIFT_BITS)
    mul_a : Out(signed(cw + 1)) array
        ``S_i - C_ji``.
    mul_b : Out(signed(tw + 1)) array
        ``T_j``.
    product : In(signed) array
        ``mul_a * mul_b`` from the shared multipliers, ``MUL_LATENCY`` cycles later.
    c_new : Out(unsigned(cw)) array
    """

    #: Cycles from the inputs to their ``c_new``: the product, then the shift.
    latency = MUL_LATENCY + 1

    def __init__(self, *, dims, cw, tw):
        for name, v in (("dims", dims), ("cw", cw), ("tw", tw)):
            if not isinstance(v, int) or v < 1:
                raise TypeError(f"{name} must be a positive integer, not {v!r}")
        self.dims, self.cw, self.tw = dims, cw, tw
        super().__init__({
            "s": In(unsigned(cw)).array(dims),
            "c": In(unsigned(cw)).array(dims),
            "t": In(unsigned(tw)),
            "alpha_shift": In(SHIFT_BITS),
            "mul_a": Out(signed(cw + 1)).array(dims),
            "mul_b": Out(signed(tw + 1)).array(dims),
            "product": In(signed(cw + tw + 2)).array(dims),
            "c_new": Out(unsigned(cw)).array(dims),
        })

    def elaborate(self, platform):
        m = Module()
        cw, tw = self.cw, self.tw
        top = (1 << cw) - 1
        # The rate waits for the product; C for the step.
        shift = delay(m, self.alpha_shift, MUL_LATENCY, "alpha_shift")
        for i in range(self.dims):
            m.d.comb += [
                self.mul_a[i].eq(self.s[i] - self.c[i]),
                self.mul_b[i].eq(self.t),
            ]
            c = delay(m, self.c[i], self.latency, f"c{i}")
            # |T (S - C)| < 2**(tw + cw), so floor(product / 2**cw) fits in tw + 1 bits.
            q = Signal(signed(tw + 1), name=f"q{i}")
            m.d.comb += q.eq(self.product[i][cw:cw + tw + 1])
            step = Signal(signed(tw + 1), name=f"step{i}")
            m.d.sync += step.eq(shift_right(m, q, shift, f"step{i}"))
            v = Signal(signed(tw + 2), name=f"v{i}")
            m.d.comb += v.eq(c + step)
            # Saturate: negative to 0, above the top code to top.
            neg = v[-1]
            over = ~neg & v[cw:].any()
            m.d.comb += self.c_new[i].eq(Mux(neg, 0, Mux(over, top, v[:cw])))
        return m
