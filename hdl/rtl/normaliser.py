"""Normalisation unit: raw signed inputs to W-bit unsigned inputs S (Fig. 4).

S_i = clamp(floor((x_i - offset_i) * scale_i / 2**12), 0, 2**W - 1)

The product is not formed here: the normaliser runs in NORM, while the
centre-update unit's multipliers are idle, so it hands its operands to those
multipliers and takes the products back ``MUL_LATENCY`` cycles later
(``docs/arm-decoder.md``, "Shared multipliers"). That keeps a decoder at n MULT18X18 blocks.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.params import NORM_FRAC, RAW_BITS, SCALE_BITS

__all__ = ["Normaliser"]


class Normaliser(wiring.Component):
    """Combinational normaliser of ``dims`` inputs to ``width`` bits.

    Parameters
    ----------
    dims : int
        Number of inputs.
    width : int
        Bits of a normalised input.

    Attributes
    ----------
    raw, offset : In(signed(16)) arrays
        Raw input and per-dimension offset.
    scale : In(unsigned(17)) array
        Per-dimension gain, 12 fraction bits.
    mul_a, mul_b : Out arrays
        Multiplier operands ``x - offset`` (signed 17 bits) and ``scale``.
    product : In(signed(35)) array
        ``mul_a * mul_b`` from the shared multipliers.
    s : Out(unsigned(width)) array
        The normalised inputs.
    """

    def __init__(self, *, dims, width):
        if not isinstance(dims, int) or dims < 1:
            raise TypeError(f"dims must be a positive integer, not {dims!r}")
        if not isinstance(width, int) or not 1 <= width <= 24:
            raise TypeError(f"width must be an integer in 1..24, not {width!r}")
        self.dims = dims
        self.width = width
        super().__init__({
            "raw": In(signed(RAW_BITS)).array(dims),
            "offset": In(signed(RAW_BITS)).array(dims),
            "scale": In(unsigned(SCALE_BITS)).array(dims),
            "mul_a": Out(signed(RAW_BITS + 1)).array(dims),
            "mul_b": Out(signed(SCALE_BITS + 1)).array(dims),
            "product": In(signed(RAW_BITS + SCALE_BITS + 2)).array(dims),
            "s": Out(unsigned(width)).array(dims),
        })

    def elaborate(self, platform):
        m = Module()
        top = (1 << self.width) - 1
        for i in range(self.dims):
            m.d.comb += [
                self.mul_a[i].eq(self.raw[i] - self.offset[i]),
                self.mul_b[i].eq(self.scale[i]),
            ]
            v = Signal(signed(len(self.product[i]) - NORM_FRAC), name=f"v{i}")
            m.d.comb += v.eq(self.product[i] >> NORM_FRAC)
            # Saturate: negative to 0, above the top code (a bit above W-1 set) to top.
            neg = v[-1]
            over = ~neg & v[self.width:].any()
            m.d.comb += self.s[i].eq(Mux(neg, 0, Mux(over, top, v[:self.width])))
        return m
