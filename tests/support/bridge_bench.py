"""The UART bridge's frame logic (:class:`hdl.rtl.bridge.BridgeCore`) in Amaranth's
simulator, at byte level: :class:`CoreBench` offers bytes on its ``rx`` stream, takes
its ``tx`` bytes, and answers its AXI4-Lite port from a register file in Python that
logs every access (so a test sees exactly what reached the bus); and the directed
cases of the protocol (:data:`CASES`), each a function of a fresh bench, which
``tests/hdl/test_bridge.py`` runs and ``tests/hdl/test_mutants.py`` uses as a killer.
"""

from amaranth.sim import Simulator

from hdl.contract.bridge import (BAD_OP, ESC, FLAG, GLOBAL_BUSY_MASK, GLOBAL_STATUS, OKAY,
                                 SLVERR, STILL_BUSY, FrameDecoder, crc16, encode_frame,
                                 parse_reply, request_payload, stuff)
from hdl.rtl.bridge import BridgeCore

__all__ = ["CoreBench", "CASES", "UART_CASES", "run_cases", "uart_receives"]

#: The bench's register file: every word address below this is a register (OKAY),
#: any other SLVERR.
REGISTERS = 0x100


class CoreBench:
    """A :class:`BridgeCore` behind a byte source and sink, before a register file.

    Parameters
    ----------
    timeout, frame_bytes, wait_cycles
        The core's (small, so that the cases are short).
    busy_reads : int
        The first this many reads of the global STATUS show a decoder busy.
    """

    def __init__(self, *, timeout=300, frame_bytes=64, wait_cycles=40, busy_reads=0):
        self.core = BridgeCore(timeout=timeout, frame_bytes=frame_bytes,
                               wait_cycles=wait_cycles)
        self.regs = {}
        #: Every access that reached the bus: ("w", addr, data) or ("r", addr).
        self.log = []
        self.busy_reads = busy_reads
        self.sim = Simulator(self.core)
        self.sim.add_clock(1e-8)
        self.sim.add_testbench(self._driver, background=True)
        self._job = None
        self._axi_state = {}

    # ------------------------------------------------------------- the register file
    def _answer_read(self, addr):
        if addr == GLOBAL_STATUS:
            self.log.append(("r", addr))
            if self.busy_reads:
                self.busy_reads -= 1
                return GLOBAL_BUSY_MASK & 0x30000, OKAY
            return 0, OKAY
        self.log.append(("r", addr))
        if addr < REGISTERS and addr % 4 == 0:
            return self.regs.get(addr, 0), OKAY
        return 0, SLVERR

    def _answer_write(self, addr, data):
        self.log.append(("w", addr, data))
        if addr < REGISTERS and addr % 4 == 0:
            self.regs[addr] = data
            return OKAY
        return SLVERR

    def _slave_cycle(self, ctx):
        """One cycle of the AXI4-Lite slave: accept, then respond the cycle after."""
        axi, st = self.core.axi, self._axi_state
        for name in ("awready", "wready", "arready", "bvalid", "rvalid"):
            if st.get(name):
                ctx.set(getattr(axi, name), 0)
                st[name] = 0
        if st.get("b") is not None:
            ctx.set(axi.bresp, st.pop("b"))
            ctx.set(axi.bvalid, 1)
            st["bvalid"] = 1
        elif st.get("r") is not None:
            data, resp = st.pop("r")
            ctx.set(axi.rdata, data)
            ctx.set(axi.rresp, resp)
            ctx.set(axi.rvalid, 1)
            st["rvalid"] = 1
        elif st.get("busy"):
            st["busy"] = 0
        elif ctx.get(axi.awvalid) and ctx.get(axi.wvalid):
            st["b"] = self._answer_write(ctx.get(axi.awaddr), ctx.get(axi.wdata))
            ctx.set(axi.awready, 1)
            ctx.set(axi.wready, 1)
            st.update(awready=1, wready=1, busy=1)
        elif ctx.get(axi.arvalid):
            st["r"] = self._answer_read(ctx.get(axi.araddr))
            ctx.set(axi.arready, 1)
            st.update(arready=1, busy=1)

    # ------------------------------------------------------------- the line
    async def _driver(self, ctx):
        while True:
            if self._job is None:
                await self._cycle(ctx)
                continue
            self._result = await self._job(ctx)
            self._job = None

    async def _cycle(self, ctx):
        self._slave_cycle(ctx)
        await ctx.tick()

    def _run(self, job):
        self._job = job
        while self._job is not None:
            self.sim.advance()
        return self._result

    def exchange(self, data, *, gap=3, quiet=600, lost=()):
        """Offer ``data`` one byte every ``gap`` cycles (those at the indices in
        ``lost`` are offered whether or not the core is ready), then take what the
        core sends until it has been quiet for ``quiet`` cycles; returns those bytes.
        A byte offered while ``ready`` is low is lost (as the UART's would be)."""
        core = self.core

        async def job(ctx):
            out = bytearray()

            async def cycle():
                if ctx.get(core.tx.valid):
                    out.append(ctx.get(core.tx.payload))
                await self._cycle(ctx)

            ctx.set(core.tx.ready, 1)
            for byte in data:
                ctx.set(core.rx.payload, byte)
                ctx.set(core.rx.valid, 1)
                await cycle()
                ctx.set(core.rx.valid, 0)
                for _ in range(gap - 1):
                    await cycle()
            idle = 0
            while idle < quiet:
                idle = 0 if ctx.get(core.tx.valid) else idle + 1
                await cycle()
            return bytes(out)

        return self._run(job)

    def idle(self, cycles):
        """Let ``cycles`` clock cycles pass with the line quiet."""
        async def job(ctx):
            for _ in range(cycles):
                await self._cycle(ctx)
        self._run(job)

    def receiving(self):
        async def job(ctx):
            return ctx.get(self.core.receiving)
        return self._run(job)


# ------------------------------------------------------------------ helpers of the cases
def frame(seq, ops):
    """A host frame on the line."""
    return encode_frame(request_payload(seq, ops))


def replies(data):
    """The frames in ``data``, decoded (None for a bad one)."""
    return FrameDecoder().feed(data)


def reply_to(seq, ops, data):
    """The one reply in ``data``, parsed against ``ops``."""
    got = replies(data)
    assert len(got) == 1 and got[0], f"expected one good reply, got {got}"
    assert got[0][0] == seq ^ 0xFF, f"reply to frame {got[0][0] ^ 0xFF}, not {seq}"
    return parse_reply(ops, got[0][1:])


WRITES = [("w", 0x10, 0x11223344), ("w", 0x14, 0x7E7D7E7D), ("r", 0x10), ("r", 0x14)]


# ------------------------------------------------------------------ the cases
def executes_a_frame(b):
    """Writes and reads, in order, with their responses; flags and escapes in the data
    go stuffed both ways."""
    got = reply_to(5, WRITES, b.exchange(frame(5, WRITES)))
    assert got == [("w", OKAY), ("w", OKAY), ("r", (0x11223344, OKAY)),
                   ("r", (0x7E7D7E7D, OKAY))], got
    assert b.log == [("w", 0x10, 0x11223344), ("w", 0x14, 0x7E7D7E7D), ("r", 0x10),
                     ("r", 0x14)], b.log


def answers_slverr_per_access(b):
    ops = [("w", 0x200, 1), ("w", 0x20, 2), ("r", 0x202)]
    assert reply_to(1, ops, b.exchange(frame(1, ops))) == [
        ("w", SLVERR), ("w", OKAY), ("r", (0, SLVERR))]


def a_bad_crc_never_reaches_the_bus(b):
    """A bit flipped in each byte of a frame's body (each bit position in turn), and
    every bit of its sequence byte: a NAK each time, and no access."""
    body = request_payload(3, WRITES[:1]) + crc16(request_payload(3, WRITES[:1])).to_bytes(
        2, "big")
    flips = [(k, k % 8) for k in range(len(body))] + [(0, bit) for bit in range(1, 8)]
    for k, bit in flips:
        bad = bytearray(body)
        bad[k] ^= 1 << bit
        got = replies(b.exchange(bytes([FLAG]) + stuff(bad) + bytes([FLAG]), quiet=60))
        assert got == [b""], (k, bit, got)
    assert b.log == [], b.log


def a_repeated_frame_is_answered_but_not_done_again(b):
    ops = [("w", 0x20, 9), ("r", 0x20)]
    first = b.exchange(frame(7, ops))
    again = b.exchange(frame(7, ops))
    assert again == first and reply_to(7, ops, again) == [("w", OKAY), ("r", (9, OKAY))]
    assert b.log == [("w", 0x20, 9), ("r", 0x20)], b.log
    b.exchange(frame(8, ops))
    assert len(b.log) == 4, b.log


def resynchronises_after_garbage(b):
    """Bytes before a flag, a frame cut short by the next flag, a lone ESC: none of them
    is done; the good frame after them is, once."""
    ops = [("w", 0x30, 0x5A)]
    cut = frame(2, ops)[:-4]
    got = replies(b.exchange(b"\x52\x57\x00\x30" + cut + bytes([ESC]) + frame(3, ops)))
    assert got[-1] == bytes([3 ^ 0xFF, OKAY]) and all(g == b"" for g in got[:-1]), got
    assert b.log == [("w", 0x30, 0x5A)], b.log


def a_half_frame_is_dropped_after_the_timeout(b):
    """The first half of a frame, the line quiet past the timeout, the second half (and
    its closing flag): nothing is done. The same with a pause just short of the
    timeout: the frame is done."""
    ops = [("w", 0x40, 1)]
    line = frame(4, ops)
    half = len(line) // 2
    b.exchange(line[:half], quiet=1)
    assert b.receiving()
    b.idle(b.core.timeout + 5)
    assert not b.receiving()
    assert replies(b.exchange(line[half:])) == []
    assert b.log == []
    b.exchange(line[:half], quiet=1)
    b.idle(b.core.timeout - 20)
    assert reply_to(4, ops, b.exchange(line[half:])) == [("w", OKAY)]
    assert b.log == [("w", 0x40, 1)]


def bytes_during_execution_are_lost(b):
    """A frame sent while the last one is still executing is lost, and the receiver
    waits for a flag: the frame after it is done."""
    b.busy_reads = 3
    ops = [("wait",), ("w", 0x50, 1)]
    got = replies(b.exchange(frame(1, ops) + frame(2, [("w", 0x54, 2)]), gap=1))
    assert got == [bytes([1 ^ 0xFF, OKAY, OKAY])], got
    assert reply_to(3, [("w", 0x58, 3)], b.exchange(frame(3, [("w", 0x58, 3)]))) == [
        ("w", OKAY)]
    assert [e for e in b.log if e[0] == "w"] == [("w", 0x50, 1), ("w", 0x58, 3)], b.log


def a_frame_too_long_is_refused(b):
    ops = [("w", 0x4 * k, k) for k in range(b.core.frame_bytes // 7 + 1)]
    assert replies(b.exchange(frame(1, ops))) == [b""]
    assert b.log == []


def an_unknown_operation_ends_the_frame(b):
    """The operations before it are done, the entry says BAD_OP, the rest is not done;
    a truncated write is not done either."""
    payload = request_payload(1, [("w", 0x60, 1)]) + b"X" + request_payload(0, [
        ("w", 0x64, 2)])[1:]
    got = replies(b.exchange(encode_frame(payload)))
    assert got == [bytes([1 ^ 0xFF, OKAY, BAD_OP])], got
    cut = request_payload(2, [("w", 0x68, 3)])[:-2]
    assert replies(b.exchange(encode_frame(cut))) == [bytes([2 ^ 0xFF, BAD_OP])]
    assert b.log == [("w", 0x60, 1)], b.log


def a_wait_polls_status(b):
    """A wait reads the global STATUS until no decoder is busy; one still busy when its
    cycles run out answers STILL_BUSY and ends the frame."""
    b.busy_reads = 3
    ops = [("w", 0x70, 1), ("wait",), ("r", 0x70)]
    assert reply_to(1, ops, b.exchange(frame(1, ops))) == [
        ("w", OKAY), ("wait", OKAY), ("r", (1, OKAY))]
    assert b.log.count(("r", GLOBAL_STATUS)) == 4, b.log
    b.busy_reads = 1000
    got = reply_to(2, ops, b.exchange(frame(2, ops)))
    assert got == [("w", OKAY), ("wait", STILL_BUSY)], got
    assert b.log[-1] == ("r", GLOBAL_STATUS)


CASES = {f.__name__: f for f in (
    executes_a_frame, answers_slverr_per_access, a_bad_crc_never_reaches_the_bus,
    a_repeated_frame_is_answered_but_not_done_again, resynchronises_after_garbage,
    a_half_frame_is_dropped_after_the_timeout, bytes_during_execution_are_lost,
    a_frame_too_long_is_refused, an_unknown_operation_ends_the_frame, a_wait_polls_status)}


def run_cases(cases=None, bench=CoreBench):
    """Run ``cases`` (default :data:`CASES`), each on a fresh ``bench()``; the first
    failure as ``(name, message)``, or None."""
    for name, case in (CASES if cases is None else cases).items():
        try:
            case(bench())
        except AssertionError as exc:
            return name, (str(exc).splitlines() or ["assertion"])[0][:160]
    return None


# ------------------------------------------------------------------ the UART, bit by bit
def uart_receives(divisor, line):
    """The bytes :class:`hdl.rtl.uart.UartRx` gives for ``line``, a list of (level,
    cycles)."""
    from hdl.rtl.uart import UartRx
    dut = UartRx(divisor=divisor)
    sim = Simulator(dut)
    sim.add_clock(1e-8)
    got = []

    async def bench(ctx):
        for level, cycles in line + [(1, 3 * divisor)]:
            ctx.set(dut.rx, level)
            for _ in range(cycles):
                if ctx.get(dut.valid):
                    got.append(ctx.get(dut.data))
                await ctx.tick()

    sim.add_testbench(bench)
    sim.run()
    return got


def frame_bits(byte, divisor, stop=1):
    """One 8N1 character on the line, as (level, cycles)."""
    return [(bit, divisor) for bit in [0] + [(byte >> i) & 1 for i in range(8)] + [stop]]


def uart_takes_bytes_back_to_back(_bench):
    """At an odd divisor too."""
    line = []
    for b in (0x55, 0x00, 0xFF, 0x7E):
        line += frame_bits(b, 5)
    assert uart_receives(5, line) == [0x55, 0x00, 0xFF, 0x7E]


def uart_drops_a_byte_whose_stop_bit_is_low(_bench):
    line = frame_bits(0x12, 4, stop=0) + [(1, 8)] + frame_bits(0x34, 4)
    assert uart_receives(4, line) == [0x34]


def uart_ignores_a_glitch(_bench):
    """A low pulse shorter than half a bit, then a byte: only the byte."""
    assert uart_receives(6, [(1, 10), (0, 2), (1, 10)] + frame_bits(0xA5, 6)) == [0xA5]


#: Cases of the UART alone (no bench: ``run_cases(UART_CASES, bench=lambda: None)``).
UART_CASES = {f.__name__: f for f in (uart_takes_bytes_back_to_back,
                                      uart_drops_a_byte_whose_stop_bit_is_low,
                                      uart_ignores_a_glitch)}
