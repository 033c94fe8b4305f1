"""The golden model: its arithmetic by hand, its agreement with the paper's floating-point
equations within the quantisation bound, its register interface, its parameters."""

import random

import numpy as np
import pytest

from hdl.contract.float_model import FloatArmDecoder
from hdl.contract.lfsr import LFSR_TAPS, lfsr_next, lfsr_seed
from hdl.contract.model import ArmDecoderModel, OKAY, SLVERR, normalise
from hdl.contract.params import (NORM_FRAC, DecoderParams, LearningParams, normaliser_scale,
                                shift_from_rate)
from hdl.contract.regmap import register_map
from hdl.contract.errors import MbaError
from firmware.driver import ArmDecoderDriver


def test_lfsr_is_maximal_length():
    s, seen = 1, set()
    for _ in range(65535):
        seen.add(s)
        s = lfsr_next(s)
    assert s == 1 and len(seen) == 65535 and 0 not in seen
    assert lfsr_seed(0) == 1 and lfsr_seed(0x1ABCD) == 0xABCD
    assert LFSR_TAPS == 0xB400


def test_normaliser_rounds_down_and_saturates():
    scale = normaliser_scale(0, 660, 8)      # 660 cm onto 256 codes
    assert normalise(0, 0, scale, 8) == 0
    assert normalise(660, 0, scale, 8) == 255
    assert normalise(-5, 0, scale, 8) == 0
    assert normalise(330, 0, scale, 8) == (330 * scale) >> NORM_FRAC == 128
    s2 = normaliser_scale(-180, 180, 8)      # angles
    assert normalise(-180, -180, s2, 8) == 0 and normalise(0, -180, s2, 8) == 128
    with pytest.raises(MbaError, match="LOW < HIGH"):
        normaliser_scale(5, 5, 8)


def test_rates_are_nearest_powers_of_two():
    assert shift_from_rate(0.5) == 1 and shift_from_rate(0.01) == 7 and shift_from_rate(1) == 0
    with pytest.raises(MbaError, match=r"\(0, 1\]"):
        shift_from_rate(0)
    # Three-bit shifts: rates below 2**-7 get 7; RATES keeps three bits per field.
    assert shift_from_rate(2.0 ** -7) == 7 and shift_from_rate(1e-4) == 7
    model = ArmDecoderModel(DecoderParams(neurons=16))
    rates = register_map(model.params).addr("RATES")
    assert model.write(rates, 0xFFFFFFFF) == 0
    assert model.read(rates) == (0x070707, 0)
    assert (model.alpha_shift, model.gamma_shift, model.eta_shift) == (7, 7, 7)


@pytest.mark.parametrize("kw,msg", [
    ({"neurons": 1}, "neurons must be between 2 and 1024, not 1"),
    ({"neurons": 2000}, "neurons must be between 2 and 1024, not 2000"),
    ({"lanes": 3}, "lanes must be a power of two"),
    ({"neurons": 12, "lanes": 8}, "must be a multiple of lanes"),
    ({"dims": 0}, "dims must be between 1 and 8, not 0"),
    ({"width": 20}, "width must be between 4 and 16, not 20"),
    ({"width": 16, "centre_frac": 10}, "width \\+ centre_frac must be at most 24"),
    ({"neurons": "128"}, "neurons must be an integer, not '128'"),
])
def test_invalid_parameters_raise_one_clear_error(kw, msg):
    with pytest.raises(MbaError, match=msg):
        DecoderParams(**kw)


def test_invalid_learning_parameters():
    with pytest.raises(MbaError, match="pr_min must be a number in \\[0, 1\\]"):
        LearningParams(pr_min=2)
    with pytest.raises(MbaError, match="alpha must be a number in \\(0, 1\\]"):
        LearningParams(alpha=0)


def test_hdl_components_validate_their_parameters():
    from hdl.rtl.decoder import ArmDecoder
    from hdl.rtl.distance import ManhattanDistance
    with pytest.raises(TypeError, match="params must be a DecoderParams, not 'x'"):
        ArmDecoder("x")
    with pytest.raises(TypeError, match="dims must be a positive integer, not 0"):
        ManhattanDistance(dims=0, cw=8)


def test_equation_1_and_2_by_hand():
    p = DecoderParams(neurons=4, dims=2, width=8, centre_frac=8)
    m = ArmDecoderModel(p)
    m.decode([100, 100])
    t0 = m.t_ini
    r = m.decode([104, 98])
    assert r.active == (0,)
    c = (100 << 8, 100 << 8)
    s = (104 << 8, 98 << 8)
    expect = tuple(ci + ((t0 * (si - ci)) >> (16 + 1)) for ci, si in zip(c, s))
    assert m.neuron(0)[3] == expect
    # floor division: the negative step rounds toward -inf
    assert expect[1] < c[1] - (t0 * (c[1] - s[1])) // (1 << 17) + 1
    t_min = m.t_min
    assert m.neuron(0)[1] == t0 - ((t0 - t_min) >> 7)
    assert m.t_ini == t0 - ((t0 - t_min) >> 7)           # eq. (3)


def test_register_interface_matches_decode():
    p = DecoderParams(neurons=16)
    a = ArmDecoderModel(p)
    b = ArmDecoderModel(p)
    drv = ArmDecoderDriver(b, p)
    drv.configure(LearningParams())
    rng = random.Random(5)
    for _ in range(200):
        x = [rng.randrange(256), rng.randrange(256)]
        ra = a.decode(x)
        rb = drv.decode(x)
        assert ra.active == tuple(sorted(rb.active)) or sorted(ra.active) == list(rb.active)
        assert ((ra.created, ra.pruned, ra.full, ra.used)
                == (rb.created, rb.pruned, rb.full, rb.used))
    assert a.read(register_map(p).addr("CYCLES")) == b.read(register_map(p).addr("CYCLES"))


def test_unmapped_and_readonly_accesses_are_errors():
    m = ArmDecoderModel()
    rm = register_map(m.params)
    assert m.read(0x03C) == (0, SLVERR)
    assert m.write(rm.addr("ID"), 1) == SLVERR
    assert m.write(rm.addr("T_MIN"), 1, strb=0b0001) == SLVERR
    assert m.write(rm.addr("T_MIN"), 1) == OKAY and m.t_min == 1


def _float_twin(fixed):
    """A floating-point decoder in the fixed-point model's present state."""
    p = fixed.params
    scale = 1 << p.cw
    flt = FloatArmDecoder(neurons=p.neurons, dims=p.dims, t_ini=fixed.t_ini / scale,
                          t_min=fixed.t_min / scale, pr_min=fixed.pr_min / 65536,
                          alpha=2.0 ** -fixed.alpha_shift, gamma=2.0 ** -fixed.gamma_shift,
                          eta=2.0 ** -fixed.eta_shift, prune_at=fixed.prune_at,
                          rnd=lambda: fixed.lfsr / 65536)   # the draw fixed has just made
    flt.c[:] = fixed.c.T / scale
    flt.t[:] = fixed.t / scale
    flt.pr[:] = fixed.pr / 65536
    flt.valid[:] = fixed.valid
    return flt


def _cluster_inputs(rng, p, steps, spread=0.02):
    centres = np.array([[0.2, 0.2], [0.2, 0.8], [0.8, 0.2], [0.8, 0.8]])
    top = 1 << p.width
    for _ in range(steps):
        x = np.clip(centres[rng.integers(4)] + rng.normal(0, spread, 2), 0, 1 - 1 / top)
        yield [int(v * top) for v in x]                  # raw = W-bit codes (gain 1)


@pytest.mark.parametrize("seed", range(3))
def test_each_step_agrees_with_floating_point_within_quantisation(seed):
    """From the same state, one fixed-point step and one floating-point step take the
    same decisions (unless a distance lies within rounding of a threshold) and end
    within one LSB of each other."""
    p = DecoderParams(neurons=32, dims=2, width=10, centre_frac=8)
    fixed = ArmDecoderModel(p, learning=LearningParams(seed=1234 + seed, pr_min=0.5,
                                                       eta=0.25, prune_at=0))
    scale = 1 << p.cw
    lsb = 1.0 / scale
    rng = np.random.default_rng(seed)
    borderline = decided = 0
    for raw in _cluster_inputs(rng, p, 1500):
        flt = _float_twin(fixed)
        s = np.array(raw) / (1 << p.width)
        d = np.abs(flt.c - s).sum(axis=1)
        near_edge = np.any(flt.valid & (np.abs(d - flt.t) <= 2 * lsb))
        pr_before = flt.pr.copy()
        rf = fixed.decode(raw)
        active, created, pruned, full = flt.decode(s)
        if near_edge or (rf.pruned is not None and
                         abs(fixed.lfsr / 65536 - pr_before[rf.pruned]) <= 2 / 65536):
            borderline += 1
            continue
        decided += 1
        assert (set(rf.active), rf.created, rf.pruned, rf.full) == \
            (set(active), created, pruned, full)
        assert np.all(np.abs(fixed.c.T / scale - flt.c) <= lsb + 1e-12)    # one floor step
        assert np.all(np.abs(fixed.t / scale - flt.t) <= lsb + 1e-12)
        assert np.all(np.abs(fixed.pr / 65536 - flt.pr) <= 1 / 65536 + 1e-12)
        assert abs(fixed.t_ini / scale - flt.t_ini) <= lsb + 1e-12
    assert decided > 0.95 * (decided + borderline)


@pytest.mark.parametrize("seed", range(3))
def test_clustering_results_agree_with_floating_point(seed):
    """Over a whole stream: four clusters give a handful of neurons in both, with the
    fixed-point centres on the floating-point ones."""
    p = DecoderParams(neurons=64, dims=2, width=10, centre_frac=8)
    fixed = ArmDecoderModel(p, learning=LearningParams(seed=99 + seed))
    flt = _float_twin(fixed)
    rng = np.random.default_rng(seed)
    for raw in _cluster_inputs(rng, p, 3000):
        fixed.decode(raw)
        flt.decode(np.array(raw) / (1 << p.width))
    nf, nr = fixed._used, int(flt.valid.sum())
    assert 4 <= nf <= 24 and 4 <= nr <= 24 and abs(nf - nr) <= max(2, nr // 4)
    fc = fixed.c[:, fixed.valid].T / (1 << p.cw)
    rc = flt.c[flt.valid]
    # every centre lies near a centre of the other model (within a threshold's reach)
    for a, b in ((fc, rc), (rc, fc)):
        dist = np.abs(a[:, None, :] - b[None, :, :]).sum(axis=2).min(axis=1)
        assert np.all(dist < 0.1)
