"""The UART register bridge: frames from a host PC's serial line as AXI4-Lite
transactions on the coprocessor (the protocol, and the host's side, is
:mod:`hdl.contract.bridge`), and :class:`BridgeTop`, the coprocessor behind it.

The paper's system had a MicroBlaze beside the decoders; the CPU is not part of this
design. The bridge sits where the CPU's bus would be, so a host PC runs the firmware's
driver over the serial line (:class:`~hdl.contract.bridge.SerialBus`), and the LEDs
show each decoder's irq and the busy state.

:class:`BridgeCore` is the bridge at byte level, between the UART's bytes and the bus:
its receiver takes a frame into a buffer and checks its CRC and sequence number as it
closes; its executor carries out a fresh frame's operations and writes the reply into
a second buffer, which stays there for a repeated frame; its sender stuffs and sends
the reply (or a NAK) with its CRC.
"""

from amaranth import *
from amaranth.lib import stream, wiring
from amaranth.lib.crc import catalog
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ..contract.bridge import (BAD_OP, ESC, ESC_XOR, FLAG, FRAME_BYTES, FRAME_TIMEOUT_BITS,
                               GLOBAL_BUSY_MASK, GLOBAL_STATUS, MIN_FRAME, OKAY, OP_READ,
                               OP_WAIT, OP_WRITE, REPLY_BYTES, STILL_BUSY, WAIT_CYCLES)
from .bus import AxiLiteSignature
from .coprocessor import COPRO_ADDR_WIDTH, Coprocessor
from .uart import UartRx, UartTx

__all__ = ["BridgeCore", "UartBridge", "BridgeTop", "crc_processor"]


def crc_processor():
    """The protocol's CRC (:func:`hdl.contract.bridge.crc16`) over bytes, one a cycle."""
    return catalog.CRC16_IBM_3740(data_width=8).create()


def _check_int(name, value, low):
    if not isinstance(value, int) or isinstance(value, bool) or value < low:
        raise TypeError(f"{name} must be an integer >= {low}, not {value!r}")


class BridgeCore(wiring.Component):
    """The bridge between a byte stream and an AXI4-Lite manager port (module docstring;
    the protocol: :mod:`hdl.contract.bridge`).

    Parameters
    ----------
    timeout : int
        Clock cycles without a byte after which an unfinished frame is dropped.
    addr_width : int
    frame_bytes : int
        Most bytes of a frame's body (sequence, operations, CRC); longer frames are
        refused. The reply buffer holds the longest reply to such a frame.
    wait_cycles : int
        Clock cycles a wait polls STATUS before it answers STILL_BUSY.
    status_addr, busy_mask : int
        The register a wait polls, and its bits that say busy.

    Attributes
    ----------
    rx : In(stream.Signature(8))
        Bytes from the line. ``ready`` is low while a frame waits to be executed: a
        byte offered then is lost, and the receiver skips to the next flag.
    tx : Out(stream.Signature(8))
        Bytes to the line.
    axi : Out(AxiLiteSignature(addr_width))
    receiving : Out(1)
        A frame is partly received: bytes after its flag, and no timeout since.
    busy : Out(1)
        The bridge has work: a frame partly received, waiting, executing, or its reply
        (or a NAK) to send.
    """

    def __init__(self, *, timeout, addr_width=COPRO_ADDR_WIDTH, frame_bytes=FRAME_BYTES,
                 wait_cycles=WAIT_CYCLES, status_addr=GLOBAL_STATUS,
                 busy_mask=GLOBAL_BUSY_MASK):
        _check_int("timeout", timeout, 1)
        _check_int("frame_bytes", frame_bytes, MIN_FRAME + 1)
        _check_int("wait_cycles", wait_cycles, 1)
        _check_int("status_addr", status_addr, 0)
        _check_int("busy_mask", busy_mask, 0)
        if frame_bytes > FRAME_BYTES:
            raise TypeError(f"frame_bytes must be at most {FRAME_BYTES}, not {frame_bytes}")
        self.timeout = timeout
        self.addr_width = addr_width
        self.frame_bytes = frame_bytes
        #: Bytes of the longest reply payload (:data:`~hdl.contract.bridge.REPLY_BYTES`
        #: for the protocol's frames).
        self.reply_bytes = 2 + 5 * ((frame_bytes - MIN_FRAME) // 3)
        assert frame_bytes < FRAME_BYTES or self.reply_bytes == REPLY_BYTES
        self.wait_cycles = wait_cycles
        self.status_addr = status_addr
        self.busy_mask = busy_mask
        super().__init__({"rx": In(stream.Signature(8)), "tx": Out(stream.Signature(8)),
                          "axi": Out(AxiLiteSignature(addr_width)), "receiving": Out(1),
                          "busy": Out(1)})
        # The receiver's state, named here for the formal harness (hdl.formal.bridge).
        self.opened = Signal()             # a flag came, and no timeout since
        self.esc = Signal()                # the last byte was ESC
        self.count = Signal(range(frame_bytes + 1))
        self.over = Signal()               # more bytes than frame_bytes
        self.seq = Signal(8)               # the frame's first byte
        self.quiet = Signal(range(timeout + 1))
        self.pending = Signal()            # a good frame waits for (or is in) execution
        self.fresh = Signal()              # ... and its SEQ is not the last one's
        self.length = Signal(range(frame_bytes + 1))
        self.last_seq = Signal(8)
        self.have_last = Signal()
        self.nak = Signal()                # a NAK is to be sent
        self.executing = Signal()          # the executor works on a fresh frame
        self.rx_crc = crc_processor()
        self.tx_crc = crc_processor()

    def elaborate(self, platform):
        m = Module()
        m.submodules.frame = frame = Memory(shape=8, depth=self.frame_bytes, init=[])
        m.submodules.reply = reply = Memory(shape=8, depth=self.reply_bytes, init=[])
        m.submodules.rx_crc = rx_crc = self.rx_crc
        m.submodules.tx_crc = tx_crc = self.tx_crc
        reply_go = Signal()                # the executor hands the reply to the sender
        reply_len = Signal(range(self.reply_bytes + 1))
        sending = Signal()
        # the sender first: a flag that sets ``nak`` wins over the sender taking the last
        self._sender(m, reply.read_port(), tx_crc, reply_go, reply_len, sending)
        self._executor(m, frame.read_port(), reply.write_port(), reply_go, reply_len,
                       sending)
        self._receiver(m, frame.write_port(), rx_crc)
        m.d.comb += self.busy.eq(self.receiving | self.pending | sending | reply_go
                                 | self.nak)
        return m

    # ------------------------------------------------------------------ receiver
    def _receiver(self, m, wr, crc):
        """Bytes to the frame buffer; at a closing flag, the CRC and SEQ checks."""
        rx = self.rx
        partial = self.opened & ((self.count != 0) | self.esc | self.over)
        m.d.comb += [rx.ready.eq(~self.pending), self.receiving.eq(partial)]
        take = rx.valid & rx.ready
        byte = rx.payload
        value = byte ^ Mux(self.esc, ESC_XOR, 0)
        sized = self.opened & ((self.count >= MIN_FRAME) | self.over)
        good = sized & ~self.over & crc.match_detected
        m.d.comb += [wr.addr.eq(self.count), wr.data.eq(value), crc.data.eq(value)]
        with m.If(rx.valid & ~rx.ready):
            m.d.sync += self.opened.eq(0)          # a byte lost: skip to the next flag
        with m.If(take):
            m.d.sync += self.quiet.eq(0)
            with m.If(byte == FLAG):
                m.d.comb += crc.start.eq(1)
                m.d.sync += [self.opened.eq(1), self.esc.eq(0), self.count.eq(0),
                             self.over.eq(0)]
                self._close(m, good, sized)
            with m.Elif(byte == ESC):
                m.d.sync += self.esc.eq(self.opened)
            with m.Elif(self.opened):
                m.d.sync += self.esc.eq(0)
                with m.If(self.count == self.frame_bytes):
                    m.d.sync += self.over.eq(1)
                with m.Else():
                    m.d.comb += [wr.en.eq(1), crc.valid.eq(1)]
                    m.d.sync += self.count.eq(self.count + 1)
                    with m.If(self.count == 0):
                        m.d.sync += self.seq.eq(value)
        with m.Elif(partial & (self.quiet == self.timeout)):
            m.d.sync += self.opened.eq(0)          # a half frame: dropped
        with m.Elif(partial):
            m.d.sync += self.quiet.eq(self.quiet + 1)

    def _close(self, m, good, sized):
        """A flag ends a frame: a good one waits for the executor (``fresh`` unless its
        SEQ is the last one's); a bad one of at least MIN_FRAME bytes gets a NAK."""
        with m.If(good):
            m.d.sync += [self.pending.eq(1), self.length.eq(self.count),
                         self.fresh.eq(~self.have_last | (self.seq != self.last_seq)),
                         self.last_seq.eq(self.seq), self.have_last.eq(1)]
        with m.Elif(sized):
            m.d.sync += self.nak.eq(1)

    # ------------------------------------------------------------------ executor
    def _executor(self, m, rd, wr, reply_go, reply_len, sending):
        """The operations of a pending fresh frame on the bus, their entries into the
        reply buffer; a repeated frame's stored reply goes again."""
        axi = self.axi
        ptr = Signal(range(self.frame_bytes + 1))
        end = Signal(range(self.frame_bytes + 1))
        wptr = Signal(range(self.reply_bytes + 1))
        op = Signal(8)
        code = Signal(8)                   # the frame's byte at ptr, a cycle late
        need = Signal(3)
        args = Signal(48)                  # address (16) and data (32), MSB first
        entry = Signal(40)                 # entry bytes, sent MSB first
        left = Signal(3)
        stop = Signal()                    # the entry ends execution
        wait = Signal(range(self.wait_cycles + 1))
        m.d.comb += [rd.addr.eq(ptr), wr.addr.eq(wptr), wr.data.eq(entry[32:40]),
                     axi.awaddr.eq(args[32:48]), axi.wdata.eq(args[:32]),
                     axi.wstrb.eq(0b1111), axi.bready.eq(1), axi.rready.eq(1),
                     axi.araddr.eq(Mux(op == OP_WAIT, self.status_addr, args[:16]))]
        idle = ~sending & ~reply_go & ~self.nak
        with m.FSM():
            with m.State("IDLE"):
                with m.If(self.pending & idle & self.fresh):
                    m.d.sync += [ptr.eq(1), end.eq(self.length - 2), wptr.eq(0),
                                 entry.eq(Cat(C(0, 32), ~self.seq)), left.eq(1),
                                 stop.eq(0)]
                    m.next = "ENTRY"
                with m.Elif(self.pending & idle):
                    m.d.sync += [reply_go.eq(1), self.pending.eq(0)]
            with m.State("ENTRY"):                 # one entry byte a cycle
                m.d.comb += [wr.en.eq(1), self.executing.eq(1)]
                m.d.sync += [wptr.eq(wptr + 1), entry.eq(entry << 8), left.eq(left - 1)]
                with m.If((left == 1) & stop):
                    m.next = "DONE"
                with m.Elif(left == 1):
                    m.next = "OP"
            with m.State("OP"):                    # the read port shows frame[ptr]
                m.d.comb += self.executing.eq(1)
                # the operation's byte registered: the block RAM's read data decides
                # the next state a cycle later, not through it (the board's clock)
                m.d.sync += code.eq(rd.data)
                with m.If(ptr == end):
                    m.next = "DONE"
                with m.Else():
                    m.next = "OP_TAKE"
            with m.State("OP_TAKE"):
                m.d.comb += self.executing.eq(1)
                self._take_op(m, code, ptr, op, need, entry, left, stop, wait)
            with m.State("ARG"):
                m.d.comb += self.executing.eq(1)
                with m.If(ptr == end):             # a truncated operation
                    m.d.sync += [entry.eq(Cat(C(0, 32), C(BAD_OP, 8))), left.eq(1),
                                 stop.eq(1)]
                    m.next = "ENTRY"
                with m.Else():
                    m.next = "ARG_TAKE"
            with m.State("ARG_TAKE"):
                m.d.comb += self.executing.eq(1)
                m.d.sync += [args.eq(Cat(rd.data, args[:40])), ptr.eq(ptr + 1),
                             need.eq(need - 1)]
                with m.If(need != 1):
                    m.next = "ARG"
                with m.Elif(op == OP_WRITE):
                    m.next = "WRITE"
                with m.Else():
                    m.next = "READ"
            self._bus_states(m, op, entry, left, stop, wait)
            with m.State("DONE"):
                m.d.comb += self.executing.eq(1)
                m.d.sync += [reply_len.eq(wptr), reply_go.eq(1), self.pending.eq(0)]
                m.next = "IDLE"

    def _take_op(self, m, code, ptr, op, need, entry, left, stop, wait):
        m.d.sync += [op.eq(code), ptr.eq(ptr + 1), wait.eq(self.wait_cycles)]
        with m.If(code == OP_WRITE):
            m.d.sync += need.eq(6)
            m.next = "ARG"
        with m.Elif(code == OP_READ):
            m.d.sync += need.eq(2)
            m.next = "ARG"
        with m.Elif(code == OP_WAIT):
            m.next = "READ"
        with m.Else():
            m.d.sync += [entry.eq(Cat(C(0, 32), C(BAD_OP, 8))), left.eq(1), stop.eq(1)]
            m.next = "ENTRY"

    def _bus_states(self, m, op, entry, left, stop, wait):
        """WRITE and READ (a wait's too) issue the transaction; their answer is the
        entry; a wait whose STATUS shows busy reads it again until ``wait`` runs out."""
        axi = self.axi
        waiting = (op == OP_WAIT) & (wait != 0)       # a wait's cycles go by
        with m.State("WRITE"):
            m.d.comb += [axi.awvalid.eq(1), axi.wvalid.eq(1), self.executing.eq(1)]
            with m.If(axi.awready & axi.wready):
                m.next = "WRITE_RESP"
        with m.State("WRITE_RESP"):
            m.d.comb += self.executing.eq(1)
            with m.If(axi.bvalid):
                m.d.sync += [entry.eq(Cat(C(0, 32), axi.bresp, C(0, 6))), left.eq(1)]
                m.next = "ENTRY"
        with m.State("READ"):
            m.d.comb += [axi.arvalid.eq(1), self.executing.eq(1)]
            with m.If(waiting):
                m.d.sync += wait.eq(wait - 1)
            with m.If(axi.arready):
                m.next = "READ_RESP"
        with m.State("READ_RESP"):
            m.d.comb += self.executing.eq(1)
            with m.If(waiting):
                m.d.sync += wait.eq(wait - 1)
            busy = (axi.rdata & self.busy_mask) != 0
            with m.If(axi.rvalid & (op == OP_READ)):
                m.d.sync += [entry.eq(Cat(axi.rdata, axi.rresp, C(0, 6))), left.eq(5)]
                m.next = "ENTRY"
            with m.Elif(axi.rvalid & ((axi.rresp != OKAY) | ~busy | (wait == 0))):
                code = Mux(axi.rresp != OKAY, axi.rresp, Mux(busy, STILL_BUSY, OKAY))
                m.d.sync += [entry.eq(Cat(C(0, 32), code, C(0, 6))), left.eq(1),
                             stop.eq(code != OKAY)]
                m.next = "ENTRY"
            with m.Elif(axi.rvalid):
                m.next = "READ"

    # ------------------------------------------------------------------ sender
    def _sender(self, m, rd, crc, reply_go, reply_len, sending):
        """FLAG, the stuffed payload (the reply buffer, or nothing for a NAK) and CRC,
        FLAG."""
        tx = self.tx
        sptr = Signal(range(self.reply_bytes + 1))
        slen = Signal(range(self.reply_bytes + 1))
        cur = Signal(8)
        part = Signal(2)                   # cur is: 0 payload, 1 CRC high, 2 CRC low
        byte = Signal(8)                   # reply[sptr], registered (as the executor's code)
        m.d.comb += [rd.addr.eq(sptr), crc.data.eq(byte)]
        with m.FSM():
            with m.State("IDLE"):
                # sptr is 0 from here on, so that NEXT's first cycle shows reply[0]
                with m.If(self.nak):
                    m.d.sync += [slen.eq(0), self.nak.eq(0), sptr.eq(0)]
                    m.next = "OPEN"
                with m.Elif(reply_go):
                    m.d.sync += [slen.eq(reply_len), reply_go.eq(0), sptr.eq(0)]
                    m.next = "OPEN"
            with m.State("OPEN"):
                m.d.comb += [sending.eq(1), tx.valid.eq(1), tx.payload.eq(FLAG),
                             crc.start.eq(1)]
                with m.If(tx.ready):
                    m.next = "NEXT"
            with m.State("NEXT"):                  # the read port shows reply[sptr]
                m.d.comb += sending.eq(1)
                m.d.sync += byte.eq(rd.data)
                with m.If(sptr == slen):
                    m.d.sync += [cur.eq(crc.crc[8:]), part.eq(1)]
                    m.next = "PUT"
                with m.Else():
                    m.next = "TAKE"
            with m.State("TAKE"):
                m.d.comb += [sending.eq(1), crc.valid.eq(1)]
                m.d.sync += [cur.eq(byte), part.eq(0), sptr.eq(sptr + 1)]
                m.next = "PUT"
            with m.State("PUT"):                   # a flag or ESC inside goes escaped
                m.d.comb += sending.eq(1)
                with m.If((cur == FLAG) | (cur == ESC)):
                    m.d.comb += [tx.valid.eq(1), tx.payload.eq(ESC)]
                    with m.If(tx.ready):
                        m.d.sync += cur.eq(cur ^ ESC_XOR)
                        m.next = "PUT_RAW"
                with m.Else():
                    m.next = "PUT_RAW"
            with m.State("PUT_RAW"):
                m.d.comb += [sending.eq(1), tx.valid.eq(1), tx.payload.eq(cur)]
                with m.If(tx.ready & (part == 1)):
                    m.d.sync += [cur.eq(crc.crc[:8]), part.eq(2)]
                    m.next = "PUT"
                with m.Elif(tx.ready & (part == 2)):
                    m.next = "CLOSE"
                with m.Elif(tx.ready):
                    m.next = "NEXT"
            with m.State("CLOSE"):
                m.d.comb += [sending.eq(1), tx.valid.eq(1), tx.payload.eq(FLAG)]
                with m.If(tx.ready):
                    m.next = "IDLE"


class UartBridge(wiring.Component):
    """UART frames to AXI4-Lite transactions: :class:`BridgeCore` between a
    :class:`~.uart.UartRx` and a :class:`~.uart.UartTx`.

    Parameters
    ----------
    divisor : int
        Clock cycles per UART bit.
    addr_width : int
    timeout_bits : int
        Bit times without a byte after which an unfinished frame is dropped.

    Attributes
    ----------
    rx : In(1)
    tx : Out(1)
    axi : Out(AxiLiteSignature(addr_width))
        The manager port.
    busy : Out(1)
        :attr:`BridgeCore.busy`, or a byte coming in or going out: while low, nothing
        happens until a byte comes (a simulated board stops its clock then,
        ``sim.cosim.board``).
    """

    def __init__(self, *, divisor, addr_width=COPRO_ADDR_WIDTH,
                 timeout_bits=FRAME_TIMEOUT_BITS):
        _check_int("divisor", divisor, 4)
        _check_int("timeout_bits", timeout_bits, 20)
        self.divisor = divisor
        self.addr_width = addr_width
        self.timeout_bits = timeout_bits
        super().__init__({"rx": In(1, init=1), "tx": Out(1, init=1),
                          "axi": Out(AxiLiteSignature(addr_width)), "busy": Out(1)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.rx = rx = UartRx(divisor=self.divisor)
        m.submodules.tx = tx = UartTx(divisor=self.divisor)
        m.submodules.core = core = BridgeCore(timeout=self.timeout_bits * self.divisor,
                                              addr_width=self.addr_width)
        wiring.connect(m, wiring.flipped(self.axi), core.axi)
        m.d.comb += [rx.rx.eq(self.rx), self.tx.eq(tx.tx),
                     core.rx.valid.eq(rx.valid), core.rx.payload.eq(rx.data),
                     tx.start.eq(core.tx.valid), tx.data.eq(core.tx.payload),
                     core.tx.ready.eq(tx.ready),
                     self.busy.eq(core.busy | rx.busy | ~tx.ready)]
        return m


class BridgeTop(wiring.Component):
    """The coprocessor behind the UART bridge: the board top without the pins.

    Parameters
    ----------
    divisor : int
        Clock cycles per UART bit.
    decoders, learning
        As for :class:`~.coprocessor.Coprocessor`.
    leds : int
        LEDs: the first ``leds - 1`` show decoders' irq lines, the last one ``busy``.
    timeout_bits : int
        As for :class:`UartBridge`.

    Attributes
    ----------
    rx : In(1)
    tx : Out(1)
    led : Out(leds)
    busy : Out(1)
        Some decoder is busy.
    bridge_busy : Out(1)
        :attr:`UartBridge.busy` (for a simulated board; no pin).
    """

    def __init__(self, *, divisor, decoders=None, learning=None, leds=8,
                 timeout_bits=FRAME_TIMEOUT_BITS):
        self.divisor = divisor
        self.timeout_bits = timeout_bits
        self.coprocessor = Coprocessor(decoders=decoders, learning=learning)
        self.leds = leds
        super().__init__({"rx": In(1, init=1), "tx": Out(1, init=1), "led": Out(leds),
                          "busy": Out(1), "bridge_busy": Out(1)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.bridge = bridge = UartBridge(divisor=self.divisor,
                                                  timeout_bits=self.timeout_bits)
        m.submodules.coprocessor = cop = self.coprocessor
        wiring.connect(m, bridge.axi, cop.s_axil)
        k = min(len(cop.irqs), self.leds - 1)
        m.d.comb += [
            bridge.rx.eq(self.rx), self.tx.eq(bridge.tx), self.busy.eq(cop.busy),
            self.bridge_busy.eq(bridge.busy),
            self.led[:k].eq(cop.irqs[:k]), self.led[-1].eq(cop.busy),
        ]
        return m
