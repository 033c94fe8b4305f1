"""The UART register bridge's framed protocol (the board top of :mod:`hdl.rtl.bridge`)
and :class:`SerialBus`, the firmware driver's register bus over it. No Amaranth: a host
talks to a board with this alone, and the tests check the bridge against it.

8N1. A frame on the line is ``FLAG body FLAG`` with the body byte-stuffed (a
:data:`FLAG` or :data:`ESC` inside it goes as :data:`ESC` and the byte XOR
:data:`ESC_XOR`), so a flag never occurs inside a frame: a receiver that lost its
place (a dropped, inserted or garbled byte) is back in step at the next flag. The body
is the payload and its CRC-16/CCITT-FALSE (:func:`crc16`, big-endian). Multi-byte
fields are big-endian.

==================  ==========================================================
host -> board       ``SEQ`` then one or more operations:
                    ``'W' A1 A0 D3 D2 D1 D0`` (write), ``'R' A1 A0`` (read),
                    ``'I'`` (wait until the global STATUS shows no decoder busy)
board -> host       ``SEQ ^ 0xFF`` then one entry per operation, in order:
                    a write's response byte; a read's response byte and ``D3..D0``;
                    a wait's :data:`OKAY`, :data:`SLVERR` or :data:`STILL_BUSY`
board -> host NAK   an empty payload: a frame of at least :data:`MIN_FRAME` bytes
                    came with a bad CRC (or too long), and was not executed
==================  ==========================================================

The bridge executes a frame only when its CRC is good, and a frame whose ``SEQ`` is
that of the last frame it executed is not executed again: the stored reply goes out
once more, without a bus access. Execution stops at a wait still busy after
:data:`WAIT_CYCLES` cycles (:data:`STILL_BUSY`) or at an operation it does not know
(:data:`BAD_OP`); the reply then ends with that entry, and the operations after it were
not done. A frame unfinished :data:`FRAME_TIMEOUT_BITS` bit times after its last byte
is dropped. The reply's sequence byte is inverted so that an echo of the host's own
frame (a loopback) is never taken for a reply.
"""

import dataclasses
import os

from .errors import MbaError
from .regmap import GLOBAL_ADDR

__all__ = ["FLAG", "ESC", "ESC_XOR", "OP_WRITE", "OP_READ", "OP_WAIT", "OP_ARGS",
           "ENTRY_BYTES", "OKAY", "STILL_BUSY", "SLVERR", "BAD_OP", "FRAME_BYTES",
           "REPLY_BYTES", "MIN_FRAME", "FRAME_TIMEOUT_BITS", "WAIT_CYCLES", "TRIES", "WAIT_TRIES",
           "GLOBAL_STATUS", "GLOBAL_BUSY_MASK", "DEFAULT_BAUD", "ECP5_CLOCK_HZ", "crc16", "stuff",
           "encode_frame", "FrameDecoder", "request_payload", "reply_payload", "parse_reply",
           "LinkStats", "SerialBus"]

FLAG = 0x7E
ESC = 0x7D
ESC_XOR = 0x20
OP_WRITE = ord("W")
OP_READ = ord("R")
OP_WAIT = ord("I")
#: Bytes after each operation's code in a frame, and of its entry in the reply.
OP_ARGS = {OP_WRITE: 6, OP_READ: 2, OP_WAIT: 0}
ENTRY_BYTES = {OP_WRITE: 1, OP_READ: 5, OP_WAIT: 1}
#: Entry codes: the AXI4-Lite responses, and the bridge's own.
OKAY, STILL_BUSY, SLVERR, BAD_OP = 0x00, 0x01, 0x02, 0xFF
#: Most bytes of a host frame's body (sequence, operations, CRC), unstuffed.
FRAME_BYTES = 256
#: Fewest bytes of a frame the bridge executes or refuses: a sequence and the CRC.
MIN_FRAME = 3
#: Most bytes of a reply's payload (a frame of reads only, and a bad operation).
REPLY_BYTES = 1 + ENTRY_BYTES[OP_READ] * ((FRAME_BYTES - MIN_FRAME) // 3) + 1
#: Bit times without a byte after which the bridge drops an unfinished frame.
FRAME_TIMEOUT_BITS = 1024
#: Clock cycles a wait polls the global STATUS before it answers STILL_BUSY.
WAIT_CYCLES = 1 << 16
#: Times the host sends a frame before it gives up on it.
TRIES = 8
#: Waits answered STILL_BUSY in a row after which the host gives up (2.6 s at 25 MHz).
WAIT_TRIES = 1000
#: The coprocessor's global STATUS register (:data:`~.regmap.GLOBAL_REGISTERS`) and its
#: BUSY field [30:16], which a wait polls.
GLOBAL_STATUS = GLOBAL_ADDR["STATUS"]
GLOBAL_BUSY_MASK = 0x7FFF << 16
#: The board top's bit rate unless it is built for another (``hdl.rtl.board.BoardTop``).
DEFAULT_BAUD = 115200
#: The design clock of an ECP5 board top, Hz: its PLL's output from the 25 MHz
#: oscillator, unless it is built for another (``hdl.rtl.board.ECP5ClockReset``).
ECP5_CLOCK_HZ = 100_000_000

_CRC_TABLE = []
for _b in range(256):
    _c = _b << 8
    for _ in range(8):
        _c = ((_c << 1) ^ 0x1021 if _c & 0x8000 else _c << 1) & 0xFFFF
    _CRC_TABLE.append(_c)


def crc16(data, crc=0xFFFF):
    """CRC-16/CCITT-FALSE (polynomial 0x1021, initial 0xFFFF, no reflection, no final
    XOR) of ``data``; the CRC of a body that ends with its own CRC (big-endian) is 0."""
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ _CRC_TABLE[(crc >> 8) ^ b]
    return crc


def stuff(body):
    """``body`` with each FLAG and ESC escaped."""
    out = bytearray()
    for b in body:
        if b in (FLAG, ESC):
            out += bytes([ESC, b ^ ESC_XOR])
        else:
            out.append(b)
    return bytes(out)


def encode_frame(payload):
    """``payload`` as it goes on the line: flag, stuffed payload and CRC, flag."""
    body = bytes(payload) + crc16(payload).to_bytes(2, "big")
    return bytes([FLAG]) + stuff(body) + bytes([FLAG])


class FrameDecoder:
    """Bytes off the line to frames, as the bridge's receiver takes them: bytes before
    the first flag are skipped, each flag ends a frame and opens the next.

    Parameters
    ----------
    max_bytes : int
        Longest body (payload and CRC) taken; a longer frame is bad.
    """

    def __init__(self, max_bytes=REPLY_BYTES + 2):
        self.max_bytes = max_bytes
        self._open = False
        self.reset()

    def reset(self):
        """Drop a partly received frame and skip bytes up to the next flag."""
        self._open = False
        self._body = bytearray()
        self._esc = False
        self._over = False

    def feed(self, data):
        """The frames that ``data`` completes, in order: each the payload (bytes; empty
        for a NAK), or None for a bad one (CRC, too long, or shorter than a CRC)."""
        out = []
        for b in data:
            if b == FLAG:
                if self._open and (self._body or self._over):
                    out.append(self._close())
                self._open, self._body, self._esc, self._over = True, bytearray(), False, False
            elif not self._open:
                continue
            elif b == ESC:
                self._esc = True
            elif len(self._body) == self.max_bytes:
                self._over = True
            else:
                self._body.append(b ^ ESC_XOR if self._esc else b)
                self._esc = False
        return out

    def _close(self):
        body = self._body
        if self._over or len(body) < 2 or crc16(body):
            return None
        return bytes(body[:-2])


def _check_op(op):
    kind = op[0] if op else None
    if kind == "w" and len(op) in (3, 4):
        if len(op) == 4 and op[3] != 0xF:
            raise MbaError("the UART bridge writes whole words only")
        return ("w", op[1], op[2] & 0xFFFFFFFF)
    if kind == "r" and len(op) == 2:
        return op
    if kind == "wait" and len(op) == 1:
        return op
    raise ValueError(f"unknown bus operation {op!r}")


def _op_bytes(op):
    if op[0] == "w":
        return bytes([OP_WRITE]) + op[1].to_bytes(2, "big") + op[2].to_bytes(4, "big")
    if op[0] == "r":
        return bytes([OP_READ]) + op[1].to_bytes(2, "big")
    return bytes([OP_WAIT])


def _op_code(op):
    return {"w": OP_WRITE, "r": OP_READ, "wait": OP_WAIT}[op[0]]


def request_payload(seq, ops):
    """The payload of a host frame: ``seq`` and ``ops`` (the driver's operations,
    :func:`firmware.driver.bus_operation`'s tuples)."""
    return bytes([seq]) + b"".join(_op_bytes(op) for op in ops)


def reply_payload(seq, results):
    """The payload of the reply to frame ``seq`` whose operations gave ``results``
    (one entry each, as :func:`parse_reply` returns them)."""
    out = bytearray([seq ^ 0xFF])
    for kind, value in results:
        if kind == "r" and value != BAD_OP:
            out += bytes([value[1]]) + value[0].to_bytes(4, "big")
        else:
            out.append(value)
    return bytes(out)


def parse_reply(ops, payload):
    """The entries of a reply ``payload`` (without its sequence byte) to ``ops``:
    a list of ``(kind, value)``, value a write's or wait's code or a read's
    ``(data, resp)``, for the operations done; execution stopped after the last one
    unless every operation has its entry. None if the payload is not a reply to
    ``ops``."""
    out, k = [], 0
    for op in ops:
        code = _op_code(op)
        if k == len(payload):
            return None
        if payload[k] == BAD_OP:
            return out + [(op[0], BAD_OP)] if k + 1 == len(payload) else None
        n = ENTRY_BYTES[code]
        if k + n > len(payload):
            return None
        entry = payload[k:k + n]
        k += n
        if code == OP_READ:
            out.append(("r", (int.from_bytes(entry[1:], "big"), entry[0])))
        else:
            out.append((op[0], entry[0]))
        if code == OP_WAIT and entry[0] != OKAY:
            return out if k == len(payload) else None
    return out if k == len(payload) else None


@dataclasses.dataclass
class LinkStats:
    """What a :class:`SerialBus` saw on its line."""

    frames: int = 0          # frames answered
    sends: int = 0           # frames sent, first tries and retries
    accesses: int = 0        # reads and writes answered
    timeouts: int = 0        # tries that got no reply in time
    naks: int = 0            # tries the bridge refused (a bad CRC on its side)
    bad_replies: int = 0     # replies with a bad CRC, or not the shape of the frame
    echoes: int = 0          # the host's own frame came back
    stale: int = 0           # good replies to an earlier frame (a late or repeated reply)
    bytes_out: int = 0
    bytes_in: int = 0

    @property
    def retries(self):
        return self.sends - self.frames

    def figures(self):
        """The counts and the retries, as a dict (for a run's summary)."""
        return {**dataclasses.asdict(self), "retries": self.retries}


_RESP_NAMES = {OKAY: "OKAY", 1: "EXOKAY", SLVERR: "SLVERR", 3: "DECERR"}


class SerialBus:
    """The register-bus interface of the firmware's driver (``read``, ``write``,
    ``wait_idle``, ``batch``) over the UART bridge: pass any byte stream with
    ``write(bytes)`` and ``read(n)`` (a ``serial.Serial``, say), whose ``read`` returns
    fewer bytes (or none) once the line has been quiet for its timeout.

    Accesses go in frames (module docstring). With ``defer_writes`` a write is queued
    and goes in the frame of the next read, wait, batch or :meth:`flush`, in order, so
    every read returns what it would one access at a time; the write returns OKAY, and
    a queued write that got another response raises MbaError when its frame is
    answered. A frame whose reply is missing, late or bad is sent again, up to
    ``tries`` times in all; then MbaError says what was lost. A port that fails
    (OSError, pyserial's SerialException) ends in MbaError too.

    Parameters
    ----------
    stream
        The serial port.
    tries : int
        Times a frame is sent before the bus gives up on it.
    defer_writes : bool
        Queue writes (above); False sends each write in its own frame and returns its
        response.
    journal : list, optional
        If given, every answered operation is appended as ``(op, result)``, in order.
    first_seq : int, optional
        The sequence number of the session's opening frame (default: a random one, so
        that a reply of an earlier session still on its way is unlikely to match).
    """

    def __init__(self, stream, *, tries=TRIES, defer_writes=True, journal=None,
                 first_seq=None):
        if not isinstance(tries, int) or isinstance(tries, bool) or tries < 1:
            raise ValueError(f"tries must be an integer >= 1, not {tries!r}")
        if first_seq is not None and (not isinstance(first_seq, int)
                                      or isinstance(first_seq, bool)
                                      or not 0 <= first_seq <= 0xFF):
            raise ValueError(f"first_seq must be an integer in 0..255, not {first_seq!r}")
        self.first_seq = first_seq
        self.stream = stream
        self.tries = tries
        self.defer_writes = bool(defer_writes)
        self.journal = journal
        self.stats = LinkStats()
        #: The operations of the frame given up on: its writes may have been done.
        self.in_doubt = ()
        self._decoder = FrameDecoder()
        self._queue = []
        self._seq = None

    # ------------------------------------------------------------- the bus
    def write(self, addr, data, strb=0xF):
        op = _check_op(("w", addr, data, strb))
        if not self.defer_writes:
            return self._run([op])[0]
        self._queue.append(op)
        if len(self._queue) * (1 + OP_ARGS[OP_WRITE]) >= FRAME_BYTES:
            self.flush()
        return OKAY

    def read(self, addr):
        return self._run([("r", addr)])[0]

    def wait_idle(self):
        self._run([("wait",)])

    def batch(self, ops):
        """The driver's batch (:func:`firmware.driver.run_ops`), in as few frames as fit."""
        return self._run([_check_op(op) for op in ops])

    def flush(self):
        """Send the queued writes now."""
        if self._queue:
            self._run([])

    # ------------------------------------------------------------- frames
    def _run(self, ops):
        queued, self._queue = self._queue, []
        results = self._exchange(queued + ops)
        for op, resp in zip(queued, results):
            if resp != OKAY:
                raise MbaError(f"a write of 0x{op[1]:04X} got {_RESP_NAMES.get(resp, resp)} "
                               "(queued, it went with a later access)")
        return results[len(queued):]

    def _exchange(self, ops):
        """Results of ``ops``, frame after frame; a wait still busy is asked again."""
        results, k, waits = [], 0, 0
        while k < len(ops):
            frame = _fill_frame(ops, k)
            for op, (kind, value) in zip(frame, self._transact(frame)):
                if kind == "wait" and value == STILL_BUSY:
                    waits += 1
                    if waits == WAIT_TRIES:
                        raise MbaError(f"the coprocessor stayed busy for {WAIT_TRIES} waits "
                                       f"of {WAIT_CYCLES} cycles")
                    break
                if kind == "wait" and value != OKAY:
                    raise MbaError(f"waiting for the coprocessor: its STATUS "
                                   f"(0x{GLOBAL_STATUS:04X}) read got "
                                   f"{_RESP_NAMES.get(value, value)}")
                results.append(None if kind == "wait" else value)
                if self.journal is not None:
                    self.journal.append((op, results[-1]))
                k += 1
        return results

    def _sync(self):
        """Open the session: an empty frame, whatever its reply says (it may be the
        stored reply of a frame of an earlier session that had the same number)."""
        self._seq = self.first_seq if self.first_seq is not None else os.urandom(1)[0]
        self._transact([], sync=True)

    def _transact(self, ops, sync=False):
        if self._seq is None:
            self._sync()
        seq = self._seq
        self._seq = (seq + 1) & 0xFF
        wire = encode_frame(request_payload(seq, ops))
        why = []
        for _ in range(self.tries):
            self._decoder.reset()
            try:
                self.stream.write(wire)
                self.stats.sends += 1
                self.stats.bytes_out += len(wire)
                got = self._await_reply(seq, ops, wire, sync)
            except OSError as exc:
                self._give_up(ops)
                raise MbaError(f"the serial line failed{_during(seq, ops)}: {exc}; "
                               f"{_lost(ops)}") from None
            if isinstance(got, list):
                self.stats.frames += 1
                self.stats.accesses += sum(op[0] != "wait" for op in ops[:len(got)])
                return got
            why.append(got)
        self._give_up(ops)
        raise MbaError(f"no good reply{_during(seq, ops)} in {self.tries} tries "
                       f"({_reasons(why)}); {_lost(ops)}")

    def _give_up(self, ops):
        self.in_doubt = tuple(ops)
        self._queue = []

    def _await_reply(self, seq, ops, wire, sync):
        """The parsed reply to frame ``seq``, or why there is none (a short string)."""
        want = 5 + sum(ENTRY_BYTES[_op_code(op)] for op in ops)
        budget = 4 * (want + len(wire)) + 64
        got = 0
        while got < budget:
            data = self._pull(max(1, want - got))
            if not data:
                self.stats.timeouts += 1
                return "no reply"
            got += len(data)
            self.stats.bytes_in += len(data)
            for payload in self._decoder.feed(data):
                verdict = self._judge(payload, seq, ops, wire, sync)
                if verdict is not None:
                    return verdict
        self.stats.bad_replies += 1
        return "no frame"

    def _judge(self, payload, seq, ops, wire, sync):
        """A frame off the line: the reply (a list), why it is none (a string), or None
        to read on (a reply to an earlier frame)."""
        stats = self.stats
        if payload is None:
            stats.bad_replies += 1
            return "bad reply"
        if not payload:
            stats.naks += 1
            return "NAK"
        if encode_frame(payload) == wire:
            stats.echoes += 1
            return "echo"
        if payload[0] != seq ^ 0xFF:
            stats.stale += 1
            return None
        if sync:
            return []
        got = parse_reply(ops, payload[1:])
        if got is None:
            stats.bad_replies += 1
            return "bad reply"
        if got and got[-1][1] == BAD_OP:
            raise MbaError(f"the bridge does not know operation {len(got)} of frame {seq} "
                           f"({_describe(ops)}): is the board built from this version?")
        return got

    def _pull(self, want):
        """Up to ``want`` bytes: what is there, else the first to come within the
        stream's timeout (a stream without ``in_waiting`` returns when quiet)."""
        waiting = getattr(self.stream, "in_waiting", None)
        if waiting is None:
            return self.stream.read(want)
        return self.stream.read(max(1, min(want, waiting)))


def _fill_frame(ops, k):
    """The longest run of ``ops`` from ``k`` that fits in one frame."""
    size, end = MIN_FRAME, k
    while end < len(ops) and size + 1 + OP_ARGS[_op_code(ops[end])] <= FRAME_BYTES:
        size += 1 + OP_ARGS[_op_code(ops[end])]
        end += 1
    return ops[k:end]


def _describe(ops, most=4):
    parts = []
    for kind, name in (("w", "write"), ("r", "read")):
        addrs = [f"0x{op[1]:04X}" for op in ops if op[0] == kind]
        if addrs:
            more = f", ... ({len(addrs)} in all)" if len(addrs) > most else ""
            parts.append(f"{len(addrs)} {name}{'s' * (len(addrs) > 1)} of "
                         + ", ".join(addrs[:most]) + more)
    waits = sum(op[0] == "wait" for op in ops)
    if waits:
        parts.append(f"{waits} wait{'s' * (waits > 1)}")
    return "; ".join(parts) or "the session's opening frame"


def _during(seq, ops):
    return f" during frame {seq} ({_describe(ops)})"


def _lost(ops):
    if any(op[0] == "w" for op in ops):
        return "its writes may or may not have been done, its reads are lost"
    return "nothing was written"


def _reasons(why):
    counts = {}
    for w in why:
        counts[w] = counts.get(w, 0) + 1
    return ", ".join(f"{n} x {w}" for w, n in counts.items())
