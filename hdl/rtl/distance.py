"""Manhattan-distance calculation unit (Fig. 4, step 2): d(S, C_j) = sum_i |S_i - C_ji|."""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["ManhattanDistance"]


class ManhattanDistance(wiring.Component):
    """L1 distance between two ``dims``-vectors of ``cw``-bit coordinates, in a pipeline
    of two stages: ``d`` is the distance of the ``s`` and ``c`` of two cycles before
    (the terms |S_i - C_i| registered, then their sum).

    Parameters
    ----------
    dims : int
        Vector length n.
    cw : int
        Bits of a coordinate (S is presented with the centre's fraction bits).

    Attributes
    ----------
    s, c : In(unsigned(cw)) arrays
    d : Out(unsigned(cw + ceil(log2(dims))))
        Registered.
    """

    #: Cycles from ``s`` and ``c`` to their ``d``.
    latency = 2

    def __init__(self, *, dims, cw):
        if not isinstance(dims, int) or dims < 1:
            raise TypeError(f"dims must be a positive integer, not {dims!r}")
        if not isinstance(cw, int) or cw < 1:
            raise TypeError(f"cw must be a positive integer, not {cw!r}")
        self.dims = dims
        self.cw = cw
        super().__init__({
            "s": In(unsigned(cw)).array(dims),
            "c": In(unsigned(cw)).array(dims),
            "d": Out(unsigned(cw + (dims - 1).bit_length())),
        })

    def elaborate(self, platform):
        m = Module()
        cw = self.cw
        terms = []
        signs = []
        for i in range(self.dims):
            diff = Signal(signed(cw + 1), name=f"diff{i}")
            m.d.comb += diff.eq(self.s[i] - self.c[i])
            # |diff| = (diff XOR sign) + sign: the XOR folds into the adder's LUTs and
            # the +1 of each negative term is added once, as a count of the signs.
            sign = diff[cw]
            ones = Signal(cw, name=f"ones{i}")
            neg = Signal(name=f"neg{i}")
            m.d.sync += [ones.eq(diff[:cw] ^ sign.replicate(cw)), neg.eq(sign)]
            terms.append(ones)
            signs.append(neg)
        # A balanced adder tree keeps the LUT depth at log2(n) adders.
        while len(terms) > 1:
            terms = [terms[k] + terms[k + 1] if k + 1 < len(terms) else terms[k]
                     for k in range(0, len(terms), 2)]
        m.d.sync += self.d.eq(terms[0] + sum(signs[1:], signs[0].as_unsigned()))
        return m
