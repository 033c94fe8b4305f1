"""Pruning-mechanism unit (Fig. 4, step 5) with the LFSR that stands for rnd().

When several neurons are active and pruning is enabled (enough neurons in use), the
unit steps its LFSR once and prunes the candidate (the active neuron with the lowest
Pr) if the new LFSR state exceeds the candidate's Pr: rnd() > Pr_j with
rnd() = state / 2**16. See :mod:`hdl.contract.lfsr` for the polynomial.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.lfsr import LFSR_BITS, LFSR_RESET, LFSR_TAPS
from ..contract.params import PR_BITS

__all__ = ["Pruning"]


class Pruning(wiring.Component):
    """LFSR and the prune decision.

    Parameters
    ----------
    reset : int
        LFSR state after reset (1 to 65535).

    Attributes
    ----------
    step : In(1)
        Draw rnd(): the LFSR steps at the end of this cycle.
    candidate_pr : In(unsigned(16))
        Pr of the candidate neuron.
    prune : Out(1)
        Valid with ``step``: rnd() > Pr of the candidate.
    seed_en : In(1)
        Load ``seed`` (0 loads 1).
    seed : In(unsigned(16))
    state : Out(unsigned(16))
    """

    def __init__(self, *, reset=LFSR_RESET):
        if not isinstance(reset, int) or not 1 <= reset < (1 << LFSR_BITS):
            raise TypeError(f"reset must be an integer in 1..65535, not {reset!r}")
        self.reset = reset
        super().__init__({
            "step": In(1),
            "candidate_pr": In(unsigned(PR_BITS)),
            "prune": Out(1),
            "seed_en": In(1),
            "seed": In(unsigned(LFSR_BITS)),
            "state": Out(unsigned(LFSR_BITS)),
        })

    def elaborate(self, platform):
        m = Module()
        state = Signal(LFSR_BITS, init=self.reset)
        nxt = Signal(LFSR_BITS)
        m.d.comb += [
            nxt.eq((state >> 1) ^ Mux(state[0], LFSR_TAPS, 0)),
            self.state.eq(state),
            self.prune.eq(nxt > self.candidate_pr),
        ]
        with m.If(self.seed_en):
            m.d.sync += state.eq(Mux(self.seed == 0, 1, self.seed))
        with m.Elif(self.step):
            m.d.sync += state.eq(nxt)
        return m
