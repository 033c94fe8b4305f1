"""Formal properties of the RTL (``hdl/formal/``), checked by SymbiYosys with z3
(boolector for the decoder and collision harnesses, where z3 takes minutes). Only the
AXI4-Lite slave's properties are proven (k-induction, unbounded); the decoder's, the
busy write's, the reset's and the collision harnesses' are checked to the depth each
test names (bounded model checks, which say nothing past that depth). Every cover is
reached, so that no assertion holds vacuously."""

import pytest

from hdl.contract.params import DecoderParams
from hdl.formal import (AxiLiteSlaveProperties, BusyWriteProperties,
                            CollisionProperties, CoprocessorCollisionProperties,
                            DecoderProperties, ResetProperties, check)

DEPTH = 24      # > the acceptance bound (17 cycles), so the induction sees a whole wait


@pytest.mark.parametrize("mode", ["prove", "cover"])
def test_axi_lite_slave(mode, tmp_path):
    harness = AxiLiteSlaveProperties()
    assert harness.accept_bound < DEPTH
    summary = check(harness, mode, depth=DEPTH, workdir=tmp_path)
    print(summary)
    assert "DONE (PASS" in summary


#: A decoder small enough for the solver: a decode takes at most
#: decode_cycles(SMALL, 4) = 2 + 4 + 5 + 1 + 4 + 7 = 23 cycles.
SMALL = DecoderParams(neurons=4, dims=1, width=4, lanes=1, centre_frac=0)
#: The smallest table (N = 2): the collision harness, and the cover of a full memory.
TINY = DecoderParams(neurons=2, dims=1, width=4, lanes=1, centre_frac=0)


def test_decoder_bounded(tmp_path):
    """44 cycles from reset (~90 s with boolector; z3 takes 6 minutes at 32): the clear
    after reset, a decode that creates and one that updates, the third decode's
    prune (the covers below); the ACTIVE read-back is the next test."""
    summary = check(DecoderProperties(SMALL, active_list=False), "bmc", depth=44,
                    workdir=tmp_path, solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary


def test_decoder_active_list_reads_back(tmp_path):
    """With the ACTIVE reads (~60 s at depth 36: the lists of a create and an update;
    each step costs several times more with them, 44 took 4-7 minutes)."""
    summary = check(DecoderProperties(SMALL), "bmc", depth=36, workdir=tmp_path,
                    solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary


def test_decoder_covers(tmp_path):
    """Create (step 16), update (29), two active neurons (38) and a prune (41)."""
    summary = check(DecoderProperties(SMALL, deep_covers=True), "cover", depth=42,
                    workdir=tmp_path, solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary and summary.count("reached cover statement") == 4


def test_decoder_covers_a_full_memory(tmp_path):
    """N = 2 (TINY): create (step 14), FULL (24), update (27), prune (36), two
    active neurons (39) (~85 s with the other core busy)."""
    summary = check(DecoderProperties(TINY, deep_covers=True, full_cover=True), "cover",
                    depth=40, workdir=tmp_path, solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary and summary.count("reached cover statement") == 5


@pytest.mark.parametrize("mode,depth", [("bmc", 10), ("cover", 12)])
def test_a_write_refused_while_busy_changes_nothing(mode, depth, tmp_path):
    """Two decoders' states driven alike but for one write withheld from the second
    while the first is BUSY: they stay indistinguishable. Depth 10 with boolector
    (~36 s; z3 took ~30 s for depth 6, ~2 min for 7; boolector 105 s for 12): refused
    writes in the first cycles after reset and their effects through step 9, seen at
    once in what the states drive to the engine."""
    summary = check(BusyWriteProperties(SMALL), mode, depth=depth, workdir=tmp_path,
                    solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary


@pytest.mark.parametrize("mode,depth", [("bmc", 24), ("cover", 18)])
def test_a_reset_from_any_state_leaves_the_reset_values(mode, depth, tmp_path):
    """Reset free (the first cycle, then at will): after it, until the first write or
    start, every register reads the golden model's reset value. Depth 24 (~12 s with
    boolector; z3 took ~25 s for 14): resets during the clear after reset and in the
    middle of a decode, then reads; the covers show a reset while a decode ran (step 9)
    and after one had ended (step 14)."""
    summary = check(ResetProperties(SMALL), mode, depth=depth, workdir=tmp_path,
                    solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary


# The two-decoder harness of the table's collisions: z3 takes over ten minutes for step
# 13 of it, boolector seconds (docs/verification.md). BMC depth 16 (~20 s; 20 takes
# ~140 s) holds the clear after reset, a table commit and a first decode; the covers
# reach a collision in an updating decode at step 32.
TINY_L2 = DecoderParams(neurons=4, dims=1, width=4, lanes=2, centre_frac=0)



@pytest.mark.parametrize("params,mode,depth", [(TINY, "bmc", 16), (TINY, "cover", 34),
                                               (TINY_L2, "bmc", 11)])
def test_a_read_that_collides_with_a_write_is_never_used(params, mode, depth, tmp_path):
    """What makes ``no_rw_check`` on the table's banks sound (hdl/rtl/memory.py): a decoder
    whose colliding reads return arbitrary values answers as one whose reads do not."""
    summary = check(CollisionProperties(params, deep_covers=mode == "cover"), mode,
                    depth=depth, workdir=tmp_path, solver="boolector")
    assert "PASS" in summary
    if mode == "cover":
        assert summary.count("reached cover statement") == 3


@pytest.mark.parametrize("mode,depth", [("bmc", 12), ("cover", 10)])
def test_the_shared_engines_gated_reads_after_a_collision_are_never_used(mode, depth,
                                                                          tmp_path):
    """The same for the coprocessor's decoders, which share an engine and read through
    the block RAM's output reset (the board's design)."""
    summary = check(CoprocessorCollisionProperties(TINY), mode, depth=depth,
                    workdir=tmp_path, solver="boolector")
    assert "PASS" in summary
    if mode == "cover":
        assert summary.count("reached cover statement") == 1
