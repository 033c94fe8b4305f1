"""Faults on the serial line between a host and a simulated board, and the audit that
shows what they did: nothing wrong on the board.

- :class:`LineFaults`: what a line does to its bytes (drops, flips, duplicates and
  inserts at a byte rate, replies held past the host's timeout, the line cut after so
  many bytes), and :class:`Mangler`, which does it to each direction's bytes, seeded.
- :class:`FaultyStream`: a byte stream (``write``/``read``, as
  :class:`~hdl.contract.bridge.SerialBus` takes it) through the faults: the
  cocotbext-uart path, in the simulator's process (:class:`~.testbench.UartStream`).
- :class:`FaultProxy`: a TCP server in front of a pseudo-terminal (a simulated board,
  :mod:`.board`) that forwards bytes through the faults, so that
  ``mba run --backend serial --port socket://127.0.0.1:PORT`` runs over a bad line;
  :func:`rebaud` turns a byte stream into what a UART at another bit rate receives.
- :func:`audit`: every register and table word of the board, read over a clean line,
  against golden models that had the accesses the host believes done
  (:attr:`SerialBus.journal <hdl.contract.bridge.SerialBus>`).
"""

import dataclasses
import os
import random
import select
import socket
import threading
import time
import tty

from hdl.contract.bridge import FLAG, OKAY
from hdl.contract.model import ArmDecoderModel
from hdl.contract.regmap import COPRO_ID, GLOBAL_ADDR, GLOBAL_BASE, WINDOW_BYTES, register_map

__all__ = ["KINDS", "LineFaults", "Mangler", "FaultyStream", "FaultProxy", "rebaud", "ModelBus",
           "audit", "history"]

#: The byte faults, each direction: a byte lost, a bit flipped, a byte twice, a random
#: byte inserted before it.
KINDS = ("drop", "flip", "dup", "insert")


@dataclasses.dataclass(frozen=True)
class LineFaults:
    """What a line does.

    Parameters
    ----------
    rate : float
        Probability that a byte meets a fault (one of ``kinds``, chosen evenly).
    kinds : tuple of str
        Among :data:`KINDS`.
    delay_every : int
        Every this many-th reply is held back until the host has given up waiting for
        it (0: none).
    cut_after : int
        The line is cut after this many bytes in both directions (0: never).
    seed : int
    """

    rate: float = 0.0
    kinds: tuple = KINDS
    delay_every: int = 0
    cut_after: int = 0
    seed: int = 0

    def __post_init__(self):
        if not 0.0 <= self.rate <= 1.0:
            raise ValueError(f"rate must be in [0, 1], not {self.rate!r}")
        bad = [k for k in self.kinds if k not in KINDS]
        if bad or not self.kinds:
            raise ValueError(f"kinds must be some of {', '.join(KINDS)}, not {self.kinds!r}")
        for name in ("delay_every", "cut_after", "seed"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, not {v!r}")

    def to_dict(self):
        return {**dataclasses.asdict(self), "kinds": list(self.kinds)}

    @classmethod
    def from_dict(cls, d):
        return cls(**{**d, "kinds": tuple(d.get("kinds", KINDS))})


class Mangler:
    """The byte faults of one direction of a line, from a seeded generator; counts
    what it did in :attr:`done` (kind -> bytes)."""

    def __init__(self, faults, salt):
        self.faults = faults
        self.rng = random.Random(f"{faults.seed}:{salt}")
        self.done = dict.fromkeys(KINDS, 0)

    def __call__(self, data):
        f = self.faults
        if not f.rate:
            return bytes(data)
        out = bytearray()
        for b in data:
            if self.rng.random() >= f.rate:
                out.append(b)
                continue
            kind = self.rng.choice(f.kinds)
            self.done[kind] += 1
            if kind == "flip":
                out.append(b ^ (1 << self.rng.randrange(8)))
            elif kind == "dup":
                out += bytes([b, b])
            elif kind == "insert":
                out += bytes([self.rng.randrange(256), b])
        return bytes(out)


class _Cut:
    """Counts the bytes of both directions; past ``after``, the line is cut."""

    def __init__(self, after):
        self.after, self.seen = after, 0

    def take(self, data):
        """``data`` as far as the line still carries it, and whether it is now cut."""
        if not self.after:
            return data, False
        room = max(0, self.after - self.seen)
        self.seen += len(data)
        return data[:room], self.seen >= self.after


class FaultyStream:
    """A byte stream (``write``, ``read``) through :class:`LineFaults`.

    A held reply: the bytes of every ``delay_every``-th read come back empty (the host
    times out) and are returned before the next read's. Once the line is cut, ``write``
    and ``read`` raise ``OSError``.
    """

    def __init__(self, stream, faults):
        self.stream = stream
        self.faults = faults
        self.to_board = Mangler(faults, "to_board")
        self.to_host = Mangler(faults, "to_host")
        self._cut = _Cut(faults.cut_after)
        self._cut_now = False
        self._held = b""
        self._reads = 0
        #: Replies held back past the host's timeout.
        self.delayed = 0

    def _check(self):
        if self._cut_now:
            raise OSError("the line was cut")

    def write(self, data):
        self._check()
        data, self._cut_now = self._cut.take(self.to_board(data))
        self.stream.write(data)

    def read(self, n):
        self._check()
        if self._held:
            out, self._held = self._held[:n], self._held[n:]
            return out
        data = self.to_host(self.stream.read(n))
        data, self._cut_now = self._cut.take(data)
        self._reads += 1
        every = self.faults.delay_every
        if every and data and self._reads % every == 0:
            self.delayed += 1
            self._held = data
            return b""
        return data


def rebaud(data, ratio):
    """The bytes an 8N1 receiver at ``ratio`` times the sender's bit rate takes from
    ``data`` sent back to back (the sender's bit is 16 ticks; a receiver samples each
    bit in its middle, checks the start bit there, and drops a byte whose stop bit is
    low, as :class:`hdl.rtl.uart.UartRx` does)."""
    if not ratio > 0:
        raise ValueError(f"ratio must be > 0, not {ratio!r}")
    line = []
    for b in data:
        for bit in [0] + [(b >> i) & 1 for i in range(8)] + [1]:
            line += [bit] * 16
    line += [1] * 32
    bit = 16 / ratio
    out, t = bytearray(), 0
    while t < len(line):
        if line[t]:
            t += 1
            continue
        centres = [int(t + bit * (k + 0.5)) for k in range(10)]
        if centres[-1] >= len(line):
            break
        if line[centres[0]]:             # high again mid start bit: a glitch
            t += 1
            continue
        if line[centres[9]]:
            out.append(sum(line[c] << k for k, c in enumerate(centres[1:9])))
        t = centres[9]
    return bytes(out)


class FaultProxy:
    """A TCP server on 127.0.0.1 that joins one client at a time to the pseudo-terminal
    ``device`` through :class:`LineFaults` (``with FaultProxy(dev, faults) as url``
    gives the client's ``socket://`` URL).

    Parameters
    ----------
    device : str
        The pty (a simulated board's port).
    faults : LineFaults
    delay_s : float
        How long a held reply is held (past the host's timeout).
    baud_ratio : float
        The board's bit rate over the host's: bytes go through :func:`rebaud` both
        ways (1: matched).
    """

    def __init__(self, device, faults=LineFaults(), *, delay_s=1.5, baud_ratio=1.0):
        self.device, self.faults = device, faults
        self.delay_s, self.baud_ratio = delay_s, baud_ratio
        self.to_board = Mangler(faults, "to_board")
        self.to_host = Mangler(faults, "to_host")
        self.delayed = 0
        self._server = socket.create_server(("127.0.0.1", 0))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="mba-fault-proxy",
                                        daemon=True)

    def __enter__(self):
        self._thread.start()
        return f"socket://127.0.0.1:{self._server.getsockname()[1]}"

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self._server.close()

    def _serve(self):
        self._server.settimeout(0.1)
        while not self._stop.is_set():
            try:
                conn, _ = self._server.accept()
            except TimeoutError:
                continue
            with conn:
                self._forward(conn)

    def _forward(self, conn):
        fd = os.open(self.device, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(fd)
        cut = _Cut(self.faults.cut_after)
        held, release, flags = bytearray(), 0.0, 0
        try:
            while not self._stop.is_set():
                ready, _, _ = select.select([conn, fd], [], [], 0.02)
                if conn in ready:
                    data = conn.recv(4096)
                    if not data:
                        return
                    data, done = cut.take(self._line(self.to_board(data)))
                    os.write(fd, data)
                    if done:
                        return
                if fd in ready:
                    data = self.to_host(self._line(os.read(fd, 4096)))
                    data, done = cut.take(data)
                    held += data
                    every = self.faults.delay_every
                    for b in data:
                        flags += b == FLAG
                        # a reply is two flags: hold the k-th from its first flag on
                        if every and b == FLAG and flags % (2 * every) == 1 and not release:
                            release = time.monotonic() + self.delay_s
                            self.delayed += 1
                    if done:
                        conn.sendall(bytes(held))
                        return
                if held and time.monotonic() >= release:
                    conn.sendall(bytes(held))
                    held.clear()
                    release = 0.0
        finally:
            os.close(fd)

    def _line(self, data):
        return data if self.baud_ratio == 1.0 else rebaud(data, self.baud_ratio)


# ------------------------------------------------------------------ the audit
def _replay(journal, models):
    """Apply the journal's accesses to ``models`` (one per decoder window); the first
    read or response that differs from the journal's (None: not known, not compared),
    as a string, or None."""
    for op, result in journal:
        if op[0] == "wait":
            continue
        addr = op[1]
        if addr >= GLOBAL_BASE:
            if op[0] == "w":
                return f"a write to the global window (0x{addr:04X}) cannot be replayed"
            want = {GLOBAL_ADDR["ID"]: COPRO_ID,
                    GLOBAL_ADDR["CONFIG"]: len(models) | 12 << 8}.get(addr)
            if want is not None and result not in (None, (want, OKAY)):
                return f"the read of 0x{addr:04X} returned {result}, the model {want:#x}"
            continue
        k, off = divmod(addr, WINDOW_BYTES)
        model = models[k]
        got = model.write(off, op[2]) if op[0] == "w" else model.read(off)
        if result is not None and got != result:
            what = "write" if op[0] == "w" else "read"
            return f"the {what} of 0x{addr:04X} gave {result} on the board, {got} on the model"
    return None


def _state(bus, shapes):
    """Every register of each decoder's map (in one batch) and every table word, read
    over ``bus``."""
    from firmware.driver import ArmDecoderDriver, run_ops
    out = []
    for k, shape in enumerate(shapes):
        base = k * WINDOW_BYTES
        regs = register_map(shape)
        values = run_ops(bus, [("r", base + r.offset) for r in regs])
        out.append((dict(zip((r.name for r in regs), values)),
                    ArmDecoderDriver(bus, shape, base=base).read_table()))
    return out


class ModelBus:
    """Golden models on one bus, decoder k's window at k * 4 KiB (the audit's reference,
    and a board of models for its own tests)."""

    def __init__(self, models):
        self.models = models

    def read(self, addr):
        k, off = divmod(addr, WINDOW_BYTES)
        return self.models[k].read(off)

    def write(self, addr, data, strb=0xF):
        k, off = divmod(addr, WINDOW_BYTES)
        return self.models[k].write(off, data, strb)

    def wait_idle(self):
        pass


def audit(bus, shapes, journal, in_doubt=()):
    """What the board holds against what the host believes it did.

    ``journal``: every answered access of the board since it was reset, in order (a
    result None: done, its answer not known); ``in_doubt``: those of the frame the
    host gave up on (done or not, the board may be either way, up to the frame's first
    wait: a wait still busy ends a frame). The journal is replayed on fresh golden
    models (every read and response must be the model's), then every register and
    table word of each decoder is read over ``bus`` (a clean line) and compared with
    the model's, for the frame in doubt done up to each point it may have stopped.
    A board that lives on (a pseudo-terminal board serves session after session) needs
    the journal of each session, its audit's and the frame in doubt's part that was
    done (:func:`history`) before the next one's.

    Returns
    -------
    dict
        ``ok`` (bool), ``problem`` (None or the first difference), ``doubt_done``
        (how many of the frame in doubt the board did, when ``ok``).
    """
    def replayed():
        # fresh models each time: a model's register table holds closures over the
        # model itself, so a deep copy would still act on the original
        models = [ArmDecoderModel(shape) for shape in shapes]
        return models, _replay(journal, models)

    problem = replayed()[1]
    if problem:
        return {"ok": False, "problem": problem, "doubt_done": None}
    board = _state(bus, shapes)
    cuts = [0] + [i for i, op in enumerate(in_doubt) if op[0] == "wait"] + [len(in_doubt)]
    first = None
    for cut in sorted(set(cuts)):
        trial = replayed()[0]
        for op in in_doubt[:cut]:
            if op[0] == "w":
                ModelBus(trial).write(op[1], op[2])
        want = _state(ModelBus(trial), shapes)
        if want == board:
            return {"ok": True, "problem": None, "doubt_done": cut}
        first = first or _difference(board, want)
    return {"ok": False, "problem": first, "doubt_done": None}


def history(journal, in_doubt, verdict, audit_journal):
    """What a board did in a session and its audit, for the next audit's ``journal``:
    the session's answered accesses, the part of its frame in doubt the audit found done
    (answers not known), the audit's own accesses."""
    done = [(op, None) for op in in_doubt[:verdict["doubt_done"] or 0]]
    return list(journal) + done + list(audit_journal)


def _difference(board, want):
    for k, ((regs, table), (mregs, mtable)) in enumerate(zip(board, want)):
        for name in regs:
            if regs[name] != mregs[name]:
                return f"decoder {k} {name}: {regs[name]} on the board, {mregs[name]} on the model"
        for j, (a, b) in enumerate(zip(table, mtable)):
            if a != b:
                return f"decoder {k} neuron {j}: {a} on the board, {b} on the model"
    return "the states differ"
