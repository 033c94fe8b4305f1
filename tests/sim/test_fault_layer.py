"""The serial line's fault layer and its audit on their own (``sim/cosim/faults.py``), in
plain Python: each fault does what it says, a baud mismatch garbles what it should,
and the audit finds a wrong write, a write done twice and a write the host does not
know of. The runs under faults are in ``tests/sim/test_serial_faults.py``."""

import pytest

from hdl.contract.bridge import FrameDecoder, encode_frame, request_payload
from hdl.contract.model import ArmDecoderModel
from hdl.contract.params import DecoderParams
from hdl.contract.regmap import WINDOW_BYTES, register_map
from sim.cosim.faults import (KINDS, FaultyStream, LineFaults, Mangler, ModelBus, audit,
                              rebaud)

SHAPES = [DecoderParams(neurons=4, dims=2, lanes=1), DecoderParams(neurons=4, dims=1, lanes=1)]
DATA = bytes(range(256)) * 8


def board_of_models():
    """Golden models as the board the audit reads (decoder k at k * 4 KiB)."""
    return ModelBus([ArmDecoderModel(s) for s in SHAPES])


def addr(k, name):
    return k * WINDOW_BYTES + register_map(SHAPES[k]).addr(name)


def done(board, ops):
    """``ops`` done on ``board``, as the host's journal records them."""
    return [(op, board.write(*op[1:]) if op[0] == "w" else board.read(op[1])) for op in ops]


WRITES = [("w", addr(0, "T_MIN"), 7), ("w", addr(1, "T_INI"), 900),
          ("w", addr(0, "TABLE_INDEX"), 2), ("w", addr(0, "TABLE_T"), 55),
          ("w", addr(0, "TABLE_VALID"), 1), ("w", addr(0, "TABLE_CTRL"), 1)]


@pytest.mark.parametrize("kind", KINDS)
def test_each_byte_fault_does_what_it_says(kind):
    m = Mangler(LineFaults(rate=0.05, kinds=(kind,), seed=1), "to_board")
    out = m(DATA)
    n = m.done[kind]
    assert n > 0 and sum(m.done.values()) == n
    assert len(out) == len(DATA) + {"drop": -n, "flip": 0, "dup": n, "insert": n}[kind]
    if kind == "flip":
        assert sum(bin(a ^ b).count("1") for a, b in zip(out, DATA)) == n
    assert Mangler(LineFaults(rate=0.05, kinds=(kind,), seed=1), "to_board")(DATA) == out
    assert Mangler(LineFaults(), "to_board")(DATA) == DATA


def test_a_cut_line_carries_its_bytes_up_to_the_cut_then_fails():
    class Wire:
        def __init__(self):
            self.sent = b""

        def write(self, data):
            self.sent += data

        def read(self, n):
            return b""

    wire = Wire()
    line = FaultyStream(wire, LineFaults(cut_after=10))
    line.write(b"12345678")
    line.write(b"abcdef")
    assert wire.sent == b"12345678ab"
    with pytest.raises(OSError, match="the line was cut"):
        line.write(b"x")


def test_a_small_baud_mismatch_passes_a_large_one_garbles():
    frame = b"".join(encode_frame(request_payload(s, [("r", 0xF000), ("w", 0x10, s)]))
                     for s in range(40))
    assert rebaud(frame, 1.0) == frame
    assert rebaud(frame, 1.025) == rebaud(frame, 1 / 1.025) == frame
    garbled = rebaud(frame, 1.25)
    assert garbled != frame
    assert FrameDecoder().feed(garbled).count(None) + len(FrameDecoder().feed(garbled)) < 40


@pytest.mark.parametrize("kwargs, message", [
    ({"rate": 1.5}, r"^rate must be in \[0, 1\], not 1.5$"),
    ({"kinds": ("drop", "smash")}, r"^kinds must be some of drop, flip, dup, insert, not "),
    ({"cut_after": -1}, r"^cut_after must be an integer >= 0, not -1$"),
])
def test_bad_line_faults_are_one_line(kwargs, message):
    with pytest.raises(ValueError, match=message):
        LineFaults(**kwargs)


def test_the_audit_passes_a_board_that_did_what_the_host_believes():
    board = board_of_models()
    verdict = audit(board, SHAPES, done(board, WRITES))
    assert verdict == {"ok": True, "problem": None, "doubt_done": 0}


def test_the_audit_finds_a_wrong_write():
    board = board_of_models()
    journal = done(board, WRITES)
    board.write(addr(1, "T_INI"), 901)              # a garbled data byte carried out
    verdict = audit(board, SHAPES, journal)
    assert not verdict["ok"]
    assert verdict["problem"] == "decoder 1 T_INI: (901, 0) on the board, (900, 0) on the model"


def test_the_audit_finds_a_write_done_twice():
    step = ("w", addr(0, "TABLE_CTRL"), 2)           # NEXT: TABLE_INDEX + 1 (mod N)
    board = board_of_models()
    journal = done(board, WRITES + [step])
    board.write(*step[1:])                           # a repeated frame done again
    verdict = audit(board, SHAPES, journal)
    assert verdict["problem"] == "decoder 0 TABLE_INDEX: (0, 0) on the board, (3, 0) on the model"


def test_the_audit_finds_a_read_that_the_model_answers_otherwise():
    board = board_of_models()
    journal = done(board, WRITES + [("r", addr(0, "T_MIN"))])
    journal[-1] = (journal[-1][0], (8, 0))
    verdict = audit(board, SHAPES, journal)
    assert verdict["problem"].startswith(f"the read of 0x{addr(0, 'T_MIN'):04X} gave (8, 0)")


def test_the_frame_in_doubt_may_be_done_or_not_but_nothing_else():
    for k in (0, len(WRITES)):
        board = board_of_models()
        journal = done(board, WRITES[:2])
        done(board, WRITES[2:2 + k])
        verdict = audit(board, SHAPES, journal, in_doubt=tuple(WRITES[2:]))
        assert verdict["ok"], verdict
    board = board_of_models()
    journal = done(board, WRITES[:2])
    done(board, WRITES[2:3])                          # half the frame: not a way it ends
    assert not audit(board, SHAPES, journal, in_doubt=tuple(WRITES[2:]))["ok"]
