"""The UART bridge's framed protocol (``docs/serial.md``): its definition
(:mod:`hdl.contract.bridge`: CRC, stuffing, replies), the host's
:class:`~hdl.contract.bridge.SerialBus` (batching, retries, its error lines) against a
scripted board in Python, and the RTL's frame logic and UART in Amaranth's simulator
(the directed cases of ``tests/support/bridge_bench.py``)."""

import pytest
from amaranth.lib.crc import catalog

from hdl.contract.bridge import (BAD_OP, FLAG, FRAME_BYTES, OKAY, OP_ARGS, OP_WAIT,
                                 OP_WRITE, REPLY_BYTES, SLVERR, STILL_BUSY, TRIES,
                                 FrameDecoder, SerialBus, crc16, encode_frame, parse_reply,
                                 reply_payload, request_payload)
from hdl.contract.errors import MbaError
from hdl.rtl.bridge import BridgeCore, UartBridge
from tests.support.bridge_bench import CASES, UART_CASES, CoreBench


# ------------------------------------------------------------------ the definition
def test_the_crc_is_crc16_ccitt_false_as_the_rtl_computes_it():
    algo = catalog.CRC16_IBM_3740(data_width=8)
    for data in (b"", b"123456789", bytes(range(256))):
        assert crc16(data) == algo.compute(data)
    assert crc16(b"123456789") == 0x29B1
    body = b"\x01R\xf0\x00"
    assert crc16(body + crc16(body).to_bytes(2, "big")) == 0


def test_a_frame_is_stuffed_and_decodes_back():
    payload = bytes([FLAG, 0x7D, 0x5E, 0, 0xFF])
    wire = encode_frame(payload)
    assert wire[0] == wire[-1] == FLAG and FLAG not in wire[1:-1]
    dec = FrameDecoder()
    assert dec.feed(b"junk" + wire[:5]) == []
    assert dec.feed(wire[5:] + wire) == [payload, payload]
    bad = bytearray(wire)
    bad[3] ^= 0x04
    assert dec.feed(bytes(bad)) == [None]
    assert dec.feed(encode_frame(b"")) == [b""]             # a NAK


def test_a_reply_parses_against_its_frame():
    ops = [("w", 0x10, 5), ("r", 0x14), ("wait",)]
    results = [("w", OKAY), ("r", (0xDEADBEEF, OKAY)), ("wait", OKAY)]
    payload = reply_payload(3, results)
    assert payload[0] == 3 ^ 0xFF
    assert parse_reply(ops, payload[1:]) == results
    assert parse_reply(ops, payload[1:-1]) is None           # an entry short
    assert parse_reply(ops, reply_payload(3, [("w", OKAY), ("r", (1, OKAY)),
                                              ("wait", STILL_BUSY)])[1:])[-1] == (
        "wait", STILL_BUSY)
    assert parse_reply(ops, bytes([OKAY, BAD_OP])) == [("w", OKAY), ("r", BAD_OP)]


def test_the_longest_reply_fits_the_bridges_buffer():
    reads = [("r", 0)] * ((FRAME_BYTES - 3) // 3)
    assert len(request_payload(0, reads)) + 2 <= FRAME_BYTES
    assert len(reply_payload(0, [("r", (0, 0))] * len(reads))) + 1 == REPLY_BYTES
    assert BridgeCore(timeout=10).reply_bytes == REPLY_BYTES


@pytest.mark.parametrize("kwargs,message", [
    ({"timeout": 0}, "timeout must be an integer >= 1, not 0"),
    ({"timeout": 5, "frame_bytes": 3}, "frame_bytes must be an integer >= 4, not 3"),
    ({"timeout": 5, "frame_bytes": 300}, "frame_bytes must be at most 256, not 300"),
    ({"timeout": 5, "wait_cycles": True}, "wait_cycles must be an integer >= 1, not True"),
])
def test_the_core_refuses_bad_parameters(kwargs, message):
    with pytest.raises(TypeError, match=f"^{message}$"):
        BridgeCore(**kwargs)


def test_the_bridge_refuses_a_short_timeout():
    with pytest.raises(TypeError, match="^timeout_bits must be an integer >= 20, not 5$"):
        UartBridge(divisor=8, timeout_bits=5)


# ------------------------------------------------------------------ the host
class ScriptedBoard:
    """A board in Python behind a byte stream: it answers each good frame as the bridge
    does (a register file, a repeated frame's stored reply, a NAK for a bad CRC), and
    ``script`` (a list, one item a frame, popped) says what the line does to a reply:
    None (nothing), "lose", "garble", "nak", "twice" (it comes twice)."""

    def __init__(self, script=(), busy_waits=0):
        self.script = list(script)
        self.regs, self.done, self.frames = {}, [], 0
        self.busy_waits = busy_waits
        self._out = bytearray()
        self._last = None

    def write(self, data):
        for payload in FrameDecoder(FRAME_BYTES).feed(data):
            self.frames += 1
            reply = self._answer(payload)
            what = self.script.pop(0) if self.script else None
            wire = encode_frame(reply)
            if what == "garble":
                wire = wire[:2] + bytes([wire[2] ^ 1]) + wire[3:]
            elif what == "nak":
                wire = encode_frame(b"")
            elif what == "twice":
                wire += wire
            if what != "lose":
                self._out += wire

    def _answer(self, payload):
        if payload is None:
            return b""
        if self._last and self._last[0] == payload[0]:
            return self._last[1]
        ops, k = [], 1
        while k < len(payload):
            code = payload[k]
            args = payload[k + 1:k + 1 + OP_ARGS[code]]
            k += 1 + OP_ARGS[code]
            if code == OP_WAIT:
                ops.append("wait")
            elif code == OP_WRITE:
                ops.append(("w", int.from_bytes(args[:2], "big"), int.from_bytes(args[2:], "big")))
            else:
                ops.append(("r", int.from_bytes(args, "big")))
        results = []
        for op in ops:
            if op == "wait":
                if self.busy_waits:
                    self.busy_waits -= 1
                    results.append(("wait", STILL_BUSY))
                    break
                results.append(("wait", OKAY))
            elif op[0] == "w":
                self.done.append(op)
                self.regs[op[1]] = op[2]
                results.append(("w", OKAY if op[1] < 0x100 else SLVERR))
            else:
                results.append(("r", (self.regs.get(op[1], 0), OKAY)))
        reply = reply_payload(payload[0], results)
        self._last = (payload[0], reply)
        return reply

    def read(self, n):
        out, self._out = bytes(self._out[:n]), self._out[n:]
        return out


def test_writes_go_with_the_next_read_in_one_frame():
    board = ScriptedBoard()
    bus = SerialBus(board, first_seq=9)
    assert bus.write(0x10, 1) == OKAY and bus.write(0x14, 2) == OKAY
    assert board.frames == 0
    assert bus.read(0x14) == (2, OKAY)
    assert board.frames == 2                     # the session's opening frame, then one
    assert bus.batch([("w", 0x18, 3), ("wait",), ("r", 0x18), ("r", 0x10)]) == [
        OKAY, None, (3, OKAY), (1, OKAY)]
    assert board.frames == 3 and bus.stats.accesses == 6 and bus.stats.retries == 0


def test_a_batch_longer_than_a_frame_goes_in_several():
    board = ScriptedBoard()
    bus = SerialBus(board, first_seq=0)
    ops = [("w", 4 * (k % 60), k) for k in range(100)] + [("r", 4 * k) for k in range(60)]
    got = bus.batch(ops)
    assert got[:100] == [OKAY] * 100
    assert got[100:] == [(j + 60 if j < 40 else j, OKAY) for j in range(60)]
    assert board.frames == 1 + 4


def test_a_deferred_write_that_got_slverr_is_reported_with_the_next_access():
    bus = SerialBus(ScriptedBoard(), first_seq=0)
    bus.write(0x200, 1)
    with pytest.raises(MbaError, match=r"^a write of 0x0200 got SLVERR \(queued, it went "
                                       r"with a later access\)$"):
        bus.read(0x10)


def test_a_lost_garbled_or_refused_reply_is_asked_again():
    board = ScriptedBoard([None, "lose", "garble", "nak", "twice", None])
    bus = SerialBus(board, first_seq=0)
    bus.write(0x20, 7)
    assert bus.read(0x20) == (7, OKAY)
    assert board.done == [("w", 0x20, 7)]                # done once
    assert bus.read(0x20) == (7, OKAY)                   # past the second copy
    s = bus.stats
    assert (s.timeouts, s.bad_replies, s.naks, s.stale, s.retries) == (1, 1, 1, 1, 3)


def test_a_frame_lost_every_time_ends_in_one_line_that_says_what_was_lost():
    board = ScriptedBoard([None] + ["lose"] * TRIES)
    journal = []
    bus = SerialBus(board, first_seq=0, journal=journal)
    bus.write(0x30, 1)
    with pytest.raises(MbaError) as exc:
        bus.batch([("w", 0x34, 2), ("r", 0x30)])
    assert str(exc.value) == (
        "no good reply during frame 1 (2 writes of 0x0030, 0x0034; 1 read of 0x0030) in 8 "
        "tries (8 x no reply); its writes may or may not have been done, its reads are "
        "lost")
    assert bus.in_doubt == (("w", 0x30, 1), ("w", 0x34, 2), ("r", 0x30)) and journal == []


def test_wait_idle_tells_busy_from_idle_and_from_an_error():
    board = ScriptedBoard(busy_waits=2)
    bus = SerialBus(board, first_seq=0)
    bus.wait_idle()
    assert board.frames == 1 + 3                          # asked until idle

    for resp, name in ((SLVERR, "SLVERR"), (3, "DECERR")):
        class ErrorBoard(ScriptedBoard):
            def _answer(self, payload, resp=resp):
                return reply_payload(payload[0], [("wait", resp)] if len(payload) > 1 else [])
        with pytest.raises(MbaError, match=r"^waiting for the coprocessor: its STATUS "
                                           rf"\(0xF00C\) read got {name}$"):
            SerialBus(ErrorBoard(), first_seq=0).wait_idle()


def test_a_bridge_that_does_not_know_an_operation_is_one_line():
    class OldBoard(ScriptedBoard):
        def _answer(self, payload):
            return reply_payload(payload[0], [("r", BAD_OP)] if len(payload) > 1 else [])
    with pytest.raises(MbaError, match="does not know operation 1 of frame 1 .* built from "
                                       "this version"):
        SerialBus(OldBoard(), first_seq=0).read(0x10)


def test_a_failing_port_is_one_line():
    class Broken(ScriptedBoard):
        def read(self, n):
            raise OSError("device disconnected")
    with pytest.raises(MbaError, match=r"^the serial line failed during frame 0 \(the "
                                       r"session's opening frame\): device disconnected; "
                                       r"nothing was written$"):
        SerialBus(Broken(), first_seq=0).read(0)


# ------------------------------------------------------------------ the RTL
@pytest.mark.parametrize("name", list(CASES))
def test_bridge_core(name):
    CASES[name](CoreBench())


@pytest.mark.parametrize("name", list(UART_CASES))
def test_uart(name):
    UART_CASES[name](None)
