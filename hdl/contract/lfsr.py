"""The LFSR that stands for the paper's rnd() (step 5).

A 16-bit Galois LFSR with the maximal-length polynomial x^16 + x^14 + x^13 + x^11 + 1
(tap mask 0xB400, shifting right): period 65,535, never 0. ``rnd()`` is the state
after one step, read as the fraction state / 2**16 in (0, 1).
"""

LFSR_BITS = 16
LFSR_TAPS = 0xB400
LFSR_RESET = 0xACE1


def lfsr_next(state):
    """The state after one step."""
    lsb = state & 1
    state >>= 1
    if lsb:
        state ^= LFSR_TAPS
    return state


def lfsr_seed(value):
    """What a write of ``value`` to the LFSR register stores: its low 16 bits, 0 -> 1."""
    value &= (1 << LFSR_BITS) - 1
    return value or 1
