"""Structural parameters of one ARM decoder and the number formats they imply.

These are the build-time choices (they shape the RTL and the memory). The run-time
learning constants (T_ini, T_min, Pr_min, the rates, the normaliser) are registers:
see :mod:`hdl.contract.regmap` and :class:`LearningParams`.

The formats are written down in ``docs/arm-decoder.md``; every quantity is an
unsigned or signed integer, and "normalised units" means the integer divided by
``2**cw`` (so a centre coordinate lies in [0, 1) and a distance or a threshold in
[0, n)).
"""

from dataclasses import dataclass

from .errors import MbaError

__all__ = ["DecoderParams", "LearningParams", "PR_BITS", "PR_ONE", "RAW_BITS",
           "NORM_FRAC", "SCALE_BITS", "SHIFT_BITS", "MAX_SHIFT", "INDEX_NONE", "MAX_NEURONS",
           "MAX_DIMS",
           "NORM_CYCLES", "READ_LATENCY", "SCAN_LATENCY", "UPDATE_LATENCY", "MUL_LATENCY",
           "REQUEST_CYCLES"]

#: Width of the deactivation parameter Pr (unsigned fraction, value Pr / 2**16).
PR_BITS = 16
#: Pr of a new neuron: the largest Pr, "1" in the paper (step 3).
PR_ONE = (1 << PR_BITS) - 1
#: Width of a raw (un-normalised) input: a signed 16-bit integer (cm, degrees, ...).
RAW_BITS = 16
#: Fraction bits of the normaliser's scale register.
NORM_FRAC = 12
#: Width of the normaliser's scale register (unsigned, so an 18-bit signed multiplier operand).
SCALE_BITS = 17
#: Bits of a rate shift (RATES fields): rates 1 .. 2**-7. Three bits, not four: each
#: bit is a stage of the four variable shifters of eqs. (1)-(3) and step 5, about 15
#: LUTs each (docs/fpga.md, section 5).
SHIFT_BITS = 3
#: The largest rate shift: the smallest rate is 2**-MAX_SHIFT.
MAX_SHIFT = (1 << SHIFT_BITS) - 1
#: Index field value meaning "no neuron" (created/pruned/unused ACTIVE slots).
INDEX_NONE = 0xFFFF
MAX_NEURONS = 1024
MAX_DIMS = 8

# The decode pipeline (docs/arm-decoder.md, "Timing"): every stage holds at most about
# two carry chains, so that the decoder closes timing near 100 MHz (docs/fpga.md, 9).
#: Cycles of NORM: x - offset, then the product (the clamp is SCAN's first cycle).
NORM_CYCLES = 2
#: Cycles from a table read's address to its data: the block RAM, then a register
#: that keeps the block RAM's clock-to-output off the datapath.
READ_LATENCY = 2
#: Cycles of a multiplier: registered operands, then a registered product.
MUL_LATENCY = 2
#: A word read in SCAN cycle k is tracked in cycle k + SCAN_LATENCY: the read, |S - C|,
#: the sum, the compare with T (SCAN lasts R + SCAN_LATENCY cycles).
SCAN_LATENCY = READ_LATENCY + 3
#: A neuron that UPDATE's walk of the active lists finds in cycle t is written back in
#: cycle t + UPDATE_LATENCY: the walk's register, the read, the word's lane, S - C, the
#: product, the rate shift, C + step (UPDATE lasts u + UPDATE_LATENCY - 1 cycles).
UPDATE_LATENCY = READ_LATENCY + 6
#: A decode or a clear asked for on the bus is registered twice before the engine
#: takes it (the write's effect, then the request): STATUS.BUSY is high that many
#: cycles before the engine's first (docs/arm-decoder.md, "Timing").
REQUEST_CYCLES = 2


def _check_int(name, value, low, high, extra=""):
    if isinstance(value, bool) or not isinstance(value, int):
        raise MbaError(f"{name} must be an integer, not {value!r}")
    if not low <= value <= high:
        raise MbaError(f"{name} must be between {low} and {high}{extra}, not {value}")


@dataclass(frozen=True, kw_only=True)
class DecoderParams:
    """Build-time shape of one ARM decoder.

    Parameters
    ----------
    neurons : int
        N, the neuron memory's depth (2 to 1024).
    dims : int
        n, the number of input dimensions (1 to 8).
    width : int
        W, bits of a normalised input S_i (4 to 16).
    lanes : int
        L, neurons read and compared per clock cycle (a power of two, 1 to 16,
        dividing ``neurons``).
    centre_frac : int
        F_C, fraction bits that a centre coordinate carries below the input's LSB,
        so that eq. (1)'s small steps accumulate (0 to 16; ``width + centre_frac``
        at most 24).
    """

    neurons: int = 128
    dims: int = 2
    width: int = 8
    lanes: int = 1
    centre_frac: int = 8

    def __post_init__(self):
        _check_int("neurons", self.neurons, 2, MAX_NEURONS)
        _check_int("dims", self.dims, 1, MAX_DIMS)
        _check_int("width", self.width, 4, 16)
        _check_int("lanes", self.lanes, 1, 16)
        if self.lanes & (self.lanes - 1):
            raise MbaError(f"lanes must be a power of two (1, 2, 4, 8 or 16), not {self.lanes}")
        if self.neurons % self.lanes or self.neurons < 2 * self.lanes:
            raise MbaError(f"neurons ({self.neurons}) must be a multiple of lanes ({self.lanes}) "
                           f"and at least twice lanes")
        _check_int("centre_frac", self.centre_frac, 0, 16)
        if self.width + self.centre_frac > 24:
            raise MbaError(f"width + centre_frac must be at most 24, not "
                           f"{self.width} + {self.centre_frac}")

    # --- derived formats -------------------------------------------------------------
    @property
    def cw(self):
        """Bits of a centre coordinate C_ji (unsigned): W + F_C."""
        return self.width + self.centre_frac

    @property
    def tw(self):
        """Bits of a distance, a threshold T_j, T_ini and T_min (unsigned)."""
        return self.cw + (self.dims - 1).bit_length()

    @property
    def index_bits(self):
        """Bits of a neuron index."""
        return max(1, (self.neurons - 1).bit_length())

    @property
    def depth(self):
        """Words per memory bank: ceil(N / L) = N / L."""
        return self.neurons // self.lanes

    @property
    def lane_bits(self):
        return (self.lanes - 1).bit_length()

    @property
    def word_bits(self):
        """Bits of one neuron's memory word: valid, Pr, T and the n centre coordinates."""
        return 1 + PR_BITS + self.tw + self.dims * self.cw

    @property
    def input_words(self):
        """32-bit INPUT words: two 16-bit raw inputs per word."""
        return (self.dims + 1) // 2

    @property
    def active_words(self):
        """32-bit ACTIVE words: two 16-bit neuron indices per word."""
        return (self.neurons + 1) // 2

    def word_layout(self):
        """Bit offsets of the fields in a neuron's memory word, LSB first.

        Returns
        -------
        dict
            ``{"c": [(lsb, width), ...], "t": (lsb, width), "pr": (lsb, width),
            "valid": (lsb, 1)}``
        """
        c = [(i * self.cw, self.cw) for i in range(self.dims)]
        t = (self.dims * self.cw, self.tw)
        pr = (t[0] + self.tw, PR_BITS)
        valid = (pr[0] + PR_BITS, 1)
        return {"c": c, "t": t, "pr": pr, "valid": valid}

    def to_dict(self):
        return {"neurons": self.neurons, "dims": self.dims, "width": self.width,
                "lanes": self.lanes, "centre_frac": self.centre_frac}

    # --- conversions between normalised real values and integers ------------------
    def t_from_real(self, value):
        """A threshold in normalised units (0 <= value < n) as an integer, rounded."""
        return _clamp(round(value * (1 << self.cw)), 0, (1 << self.tw) - 1)

    def t_to_real(self, value):
        return value / (1 << self.cw)


def pr_from_real(value):
    """A deactivation parameter in [0, 1] as a PR_BITS-bit integer, rounded."""
    return _clamp(round(value * (1 << PR_BITS)), 0, PR_ONE)


def shift_from_rate(rate):
    """The shift k whose 2**-k is nearest to ``rate`` (0 < rate <= 1), k in 0..MAX_SHIFT
    (a smaller rate gets MAX_SHIFT)."""
    if not 0 < rate <= 1:
        raise MbaError(f"a learning rate must be in (0, 1], not {rate}")
    import math
    return _clamp(round(-math.log2(rate)), 0, MAX_SHIFT)


def _clamp(v, lo, hi):
    return lo if v < lo else hi if v > hi else v


@dataclass(frozen=True, kw_only=True)
class LearningParams:
    """Run-time learning constants of the ARM algorithm, in the paper's real units.

    Distances and thresholds are in normalised units (each input dimension spans
    [0, 1), a Manhattan distance over n dimensions spans [0, n)). The three rates of
    eqs. (1), (2)/(3) and step 5 are powers of two in the hardware; the nearest one is
    used (``docs/arm-decoder.md``, "Rates as shifts").

    Parameters
    ----------
    t_ini : float
        Threshold of a new neuron (step 3), decays by eq. (3).
    t_min : float
        Floor of the thresholds, eqs. (2) and (3).
    pr_min : float
        Floor of the deactivation parameter, step 5.
    alpha : float
        Centre rate of eq. (1).
    gamma : float
        Threshold decay of eqs. (2) and (3).
    eta : float
        Pruning-rate decay of step 5.
    prune_at : int
        Pruning runs only while at least this many neurons are in use (the paper's
        "usage of the neuron reaches a certain upper limitation"); 0 = always.
    seed : int
        LFSR seed for rnd() (1 to 65535; 0 is stored as 1).
    """

    t_ini: float = 0.15
    t_min: float = 0.05
    pr_min: float = 0.9
    alpha: float = 0.5
    gamma: float = 1 / 128
    eta: float = 1 / 128
    prune_at: int = 0
    seed: int = 0xACE1

    def __post_init__(self):
        for name in ("t_ini", "t_min"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not 0 <= v < MAX_DIMS:
                raise MbaError(f"{name} must be a number in [0, dims), not {v!r}")
        if not isinstance(self.pr_min, (int, float)) or not 0 <= self.pr_min <= 1:
            raise MbaError(f"pr_min must be a number in [0, 1], not {self.pr_min!r}")
        for name in ("alpha", "gamma", "eta"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not 0 < v <= 1:
                raise MbaError(f"{name} must be a number in (0, 1], not {v!r}")
        _check_int("prune_at", self.prune_at, 0, MAX_NEURONS)
        _check_int("seed", self.seed, 0, 0xFFFF)

    def registers(self, params):
        """The register values that stand for these constants on a decoder ``params``."""
        return {
            "T_INI": params.t_from_real(self.t_ini),
            "T_MIN": params.t_from_real(self.t_min),
            "PR_MIN": pr_from_real(self.pr_min),
            "ALPHA_SHIFT": shift_from_rate(self.alpha),
            "GAMMA_SHIFT": shift_from_rate(self.gamma),
            "ETA_SHIFT": shift_from_rate(self.eta),
            "PRUNE_AT": self.prune_at,
            "LFSR": self.seed or 1,
        }

    def to_dict(self):
        return {k: getattr(self, k) for k in
                ("t_ini", "t_min", "pr_min", "alpha", "gamma", "eta", "prune_at", "seed")}


def normaliser_scale(low, high, width):
    """Scale register value that maps raw ``low..high`` onto ``0..2**width``.

    S = clamp(floor((x - low) * scale / 2**NORM_FRAC), 0, 2**width - 1), so ``high``
    lands on the top code.
    """
    if not isinstance(low, int) or not isinstance(high, int) or high <= low:
        raise MbaError(f"a normaliser range needs integers LOW < HIGH, not {low}:{high}")
    lim = 1 << (RAW_BITS - 1)
    if not (-lim <= low < lim and -lim <= high < lim):
        raise MbaError(f"a normaliser range must lie in [{-lim}, {lim - 1}], not {low}:{high}")
    scale = round((1 << (width + NORM_FRAC)) / (high - low))
    if not 1 <= scale < (1 << SCALE_BITS):
        raise MbaError(f"normaliser range {low}:{high} is too narrow for {width}-bit inputs "
                       f"(gain must stay below {1 << (SCALE_BITS - NORM_FRAC)} codes per unit)")
    return scale
