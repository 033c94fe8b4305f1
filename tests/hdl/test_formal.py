"""Formal properties of the RTL (``hdl/formal/``), checked by SymbiYosys with z3
(boolector for the decoder, collision and serial-link harnesses, where z3 takes
minutes). The AXI4-Lite slave's, the UART's transmitter and glitch, the bridge's, the
board reset's and the neuron table's collision properties are proven (k-induction,
unbounded); the decoder's, the busy write's and the reset's are proven by ABC's pdr on
the N 2 table in ``tests/hdl/test_proofs.py`` and checked here on the N 4 shape to the
depth each test names, as is the UART loopback (bounded model checks, which say
nothing past that depth).
Every cover is reached, so that no assertion holds vacuously. The deep decoder checks
and covers (minutes each) are marked ``slow``: ``pytest -m slow tests/hdl/test_formal.py``
runs them; ``make test`` checks the decoder to depth 24."""

import pytest

from hdl.contract.params import DecoderParams
from hdl.formal import (AxiLiteSlaveProperties, BridgeProperties, BusyWriteProperties,
                        CollisionProperties, CoprocessorCollisionProperties,
                        DecoderProperties, ResetProperties, BoardResetProperties,
                        UartLoopbackProperties, UartRxGlitchProperties, UartTxProperties,
                        check)

DEPTH = 24      # > the acceptance bound (17 cycles), so the induction sees a whole wait


@pytest.mark.parametrize("mode", ["prove", "cover"])
def test_axi_lite_slave(mode, tmp_path):
    harness = AxiLiteSlaveProperties()
    assert harness.accept_bound < DEPTH
    summary = check(harness, mode, depth=DEPTH, workdir=tmp_path)
    print(summary)
    assert "DONE (PASS" in summary


#: A decoder small enough for the solver: a decode takes at most
#: decode_cycles(SMALL, 4) = 2 + 4 + 5 + 1 + 4 + 7 = 23 cycles, BUSY 2 more (busy_bound).
SMALL = DecoderParams(neurons=4, dims=1, width=4, lanes=1, centre_frac=0)
#: The smallest table (N = 2): the collision harness, and the cover of a full memory.
TINY = DecoderParams(neurons=2, dims=1, width=4, lanes=1, centre_frac=0)


@pytest.mark.parametrize("depth", [24, pytest.param(44, marks=pytest.mark.slow)])
def test_decoder_bounded(depth, tmp_path):
    """44 cycles from reset (~6 minutes with boolector; z3 takes 6 minutes at 32): the
    clear after reset, a decode that creates and one that updates, the third decode's
    prune (the covers below); the ACTIVE read-back is the next test. ``make test``
    checks to depth 24: the clear after reset and the first decode, a create."""
    everything_but_readback = set(DecoderProperties.PROPERTIES) - {"readback"}
    summary = check(DecoderProperties(SMALL, properties=everything_but_readback), "bmc",
                    depth=depth, workdir=tmp_path, solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary


@pytest.mark.slow
def test_decoder_active_list_reads_back(tmp_path):
    """With the ACTIVE reads (~60 s at depth 36: the lists of a create and an update;
    each step costs several times more with them, 44 took 4-7 minutes)."""
    summary = check(DecoderProperties(SMALL), "bmc", depth=36, workdir=tmp_path,
                    solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary


@pytest.mark.slow
def test_decoder_covers(tmp_path):
    """Create (step 16), update (29), two active neurons (38) and a prune (41)."""
    summary = check(DecoderProperties(SMALL, deep_covers=True), "cover", depth=42,
                    workdir=tmp_path, solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary and summary.count("reached cover statement") == 4


@pytest.mark.slow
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


@pytest.mark.slow
@pytest.mark.parametrize("mode,depth", [("bmc", 24), ("cover", 18)])
def test_a_reset_from_any_state_leaves_the_reset_values(mode, depth, tmp_path):
    """Reset free (the first cycle, then at will): after it, until the first write or
    start, every register reads the golden model's reset value. Depth 24 (12-55 s with
    boolector; z3 took ~25 s for 14): resets during the clear after reset and in the
    middle of a decode, then reads; the covers show a reset while a decode ran (step 9)
    and after one had ended (step 14). ``make test`` proves it on this shape instead
    (``test_proofs.py``)."""
    summary = check(ResetProperties(SMALL), mode, depth=depth, workdir=tmp_path,
                    solver="boolector")
    print(summary)
    assert "DONE (PASS" in summary


# The neuron table's collisions: no bank port ever loads a collided word, proven by
# k-induction on the default decoder (N = 128, ~6 s) and on the default five-decoder
# coprocessor, the board's (~15 s), and on small shapes whose covers show that
# collisions happen and are turned into zeros (hdl/rtl/memory.py).
TINY_L2 = DecoderParams(neurons=4, dims=1, width=4, lanes=2, centre_frac=0)


@pytest.mark.parametrize("params", [TINY, TINY_L2, DecoderParams()],
                         ids=["tiny", "tiny-l2", "default"])
def test_no_read_that_collides_with_a_write_reaches_a_result(params, tmp_path):
    summary = check(CollisionProperties(params), "prove", depth=2, workdir=tmp_path,
                    solver="boolector")
    assert "successful proof by k-induction" in summary


@pytest.mark.parametrize("params", [TINY, TINY_L2], ids=["tiny", "tiny-l2"])
def test_collisions_happen_and_are_read_as_zero(params, tmp_path):
    """Covers (~15 s): a read zeroed during a decode, then STATUS shows its end; one
    while idle after a table commit, then a read."""
    summary = check(CollisionProperties(params, covers=True), "cover", depth=20,
                    workdir=tmp_path, solver="boolector")
    assert summary.count("reached cover statement") == 2


@pytest.mark.parametrize("decoders", [None, [TINY, TINY]], ids=["default", "tiny"])
def test_no_collision_reaches_a_result_in_the_coprocessor(decoders, tmp_path):
    """The coprocessor's decoders share an engine and read through the gated port."""
    summary = check(CoprocessorCollisionProperties(decoders), "prove", depth=2,
                    workdir=tmp_path, solver="boolector")
    assert "successful proof by k-induction" in summary


def test_collisions_happen_in_the_coprocessor(tmp_path):
    summary = check(CoprocessorCollisionProperties([TINY, TINY], covers=True), "cover",
                    depth=12, workdir=tmp_path, solver="boolector")
    assert summary.count("reached cover statement") == 1


# ------------------------------------------------------------------ the serial link
# UART divisor 4 (6 for the glitches: pulses up to 2 cycles are shorter than half a bit).
@pytest.mark.parametrize("mode,depth", [("prove", 66), ("cover", 44)])
def test_the_uart_transmitter_sends_each_frame_on_time(mode, depth, tmp_path):
    """k-induction of depth 66 (~30-80 s with boolector): the induction needs paths
    longer than the longest run of the counters' unreachable values (a 4-bit bit count
    from 15, 4 cycles a bit); the covers at steps 34 and 42."""
    summary = check(UartTxProperties(divisor=4), mode, depth=depth, workdir=tmp_path,
                    solver="boolector")
    assert "DONE (PASS" in summary
    if mode == "cover":
        assert summary.count("reached cover statement") == 2


@pytest.mark.parametrize("mode,depth", [("prove", 12), ("cover", 12)])
def test_a_glitch_shorter_than_half_a_bit_is_no_byte(mode, depth, tmp_path):
    """Proven by k-induction (depth 12, a few seconds); the cover at step 9."""
    summary = check(UartRxGlitchProperties(divisor=6), mode, depth=depth, workdir=tmp_path,
                    solver="boolector")
    assert "DONE (PASS" in summary
    if mode == "cover":
        assert summary.count("reached cover statement") == 1


@pytest.mark.parametrize("mode,depth", [pytest.param("bmc", 90, marks=pytest.mark.slow),
                                        ("cover", 44)])
def test_the_uart_receives_what_the_transmitter_sends(mode, depth, tmp_path):
    """Bounded: 90 cycles from reset, two frames back to back (~35 s); the cover at
    step 42."""
    summary = check(UartLoopbackProperties(divisor=4), mode, depth=depth, workdir=tmp_path,
                    solver="boolector")
    assert "DONE (PASS" in summary


@pytest.mark.parametrize("mode,depth", [("prove", 8), ("cover", 32)])
def test_the_bridge_executes_good_fresh_frames_only(mode, depth, tmp_path):
    """Proven by k-induction (depth 8, ~10 s): a frame with a bad CRC, a repeated frame
    and a half frame never reach the bus, and a half frame is dropped after the
    timeout; the covers (a fresh write on the bus at step 29, a repeated frame's reply,
    a NAK, a timeout) within 32 cycles."""
    summary = check(BridgeProperties(), mode, depth=depth, workdir=tmp_path,
                    solver="boolector")
    assert "DONE (PASS" in summary
    if mode == "cover":
        assert summary.count("reached cover statement") == 4


@pytest.mark.parametrize("shape,mode,depth", [
    ({"cycles": 16, "debounce_cycles": 1 << 20}, "prove", 4), ({}, "cover", 24)])
def test_the_board_reset_is_held_from_configuration_unlock_and_press(shape, mode, depth,
                                                                     tmp_path):
    """Proven by k-induction (depth 4, ~5 s) on the built shape: the reset is low exactly
    16 cycles after the lock and the debounced button last asked for it, and the button
    is seen only after holding still for 2^20 cycles. The covers, on a shape of 4 cycles
    and a 4-cycle debounce: the release after configuration, after an unlock, after a
    press, and a bounce of 3 cycles unseen."""
    summary = check(BoardResetProperties(**shape), mode, depth=depth, workdir=tmp_path,
                    solver="boolector")
    assert "DONE (PASS" in summary
    if mode == "cover":
        assert summary.count("reached cover statement") == 4
