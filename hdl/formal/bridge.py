"""Properties of the UART bridge's frame logic (:class:`~hdl.rtl.bridge.BridgeCore`):
a frame with a bad CRC never reaches the register bus, a repeated frame is not done
again, a half frame is dropped after the timeout."""

from amaranth import *
from amaranth.hdl import Assert, Assume, Cover
from amaranth.hdl._ast import AnySeq, Initial
from amaranth.lib import wiring

from ..contract.bridge import ESC, ESC_XOR, FLAG, MIN_FRAME
from ..rtl.bridge import BridgeCore, crc_processor
from .harness import ever

__all__ = ["BridgeProperties"]


class BridgeProperties(wiring.Component):
    """A small :class:`~hdl.rtl.bridge.BridgeCore` between a free byte stream (any byte
    in any cycle, whether the core is ready or not), a free line to the host and a free
    register bus (any response in any cycle).

    The harness keeps a reference receiver of its own, from the stream alone: the
    bytes taken since the last flag, unstuffed, their CRC (a CRC processor of its own),
    their count and first byte (the sequence number); whether a byte was lost (offered
    while ``ready`` is low) or the line was quiet for the timeout inside a frame since
    that flag; the sequence number of the last frame taken.

    Asserted:

    - the core takes a frame (``ready`` falls) exactly when a flag closes a frame of
      ``MIN_FRAME`` to ``frame_bytes`` bytes whose CRC is good, with no byte lost and
      no timeout since its opening flag: a frame with a bad CRC is never executed;
    - a bus request (AWVALID, WVALID or ARVALID) only while a taken frame is being
      executed, and only if its sequence number is not that of the frame taken before
      it (a repeated frame gets the stored reply without touching the bus);
    - a half frame (bytes after a flag) with no byte for ``timeout`` cycles is dropped:
      ``receiving`` is low from the next cycle, and bytes up to the next flag are not
      part of any frame;
    - the inductive invariant: the core's receiver state equals the reference's.

    Covered: a fresh frame with a write reaches the bus; a repeated frame is taken;
    a frame with a bad CRC is refused (a NAK goes out); a half frame times out.
    """

    def __init__(self, *, frame_bytes=10, timeout=4, wait_cycles=2):
        self.frame_bytes = frame_bytes
        self.timeout = timeout
        self.wait_cycles = wait_cycles
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = dut = BridgeCore(timeout=self.timeout, frame_bytes=self.frame_bytes,
                                            wait_cycles=self.wait_cycles)
        rst = ResetSignal()
        m.d.comb += Assume(rst == Initial())
        for port in (dut.rx.valid, dut.rx.payload, dut.tx.ready, dut.axi.awready,
                     dut.axi.wready, dut.axi.bvalid, dut.axi.bresp, dut.axi.arready,
                     dut.axi.rvalid, dut.axi.rdata, dut.axi.rresp):
            m.d.comb += port.eq(AnySeq(port.shape()))
        ref = self._reference(m, dut)
        self._properties(m, dut, ref)
        return m

    def _reference(self, m, dut):
        """The reference receiver's registers (class docstring), as a dict."""
        rx = dut.rx
        m.submodules.crc = crc = crc_processor()
        r = {"open": Signal(name="ref_open"), "esc": Signal(name="ref_esc"),
             "count": Signal(range(self.frame_bytes + 1), name="ref_count"),
             "over": Signal(name="ref_over"), "seq": Signal(8, name="ref_seq"),
             "quiet": Signal(range(self.timeout + 1), name="ref_quiet"),
             "last": Signal(8, name="ref_last"), "have": Signal(name="ref_have"),
             "good": Signal(name="ref_good"), "fresh": Signal(name="ref_fresh"),
             "crc": crc}
        taken = rx.valid & rx.ready
        byte = rx.payload
        value = Mux(r["esc"], byte ^ ESC_XOR, byte)
        partial = r["open"] & ((r["count"] != 0) | r["esc"] | r["over"])
        r["partial"] = partial
        closes = r["open"] & (r["count"] >= MIN_FRAME) & ~r["over"] & crc.match_detected
        m.d.comb += crc.data.eq(value)
        m.d.sync += r["good"].eq(0)
        with m.If(rx.valid & ~rx.ready):
            m.d.sync += r["open"].eq(0)
        with m.If(taken):
            m.d.sync += r["quiet"].eq(0)
            with m.If(byte == FLAG):
                m.d.comb += crc.start.eq(1)
                m.d.sync += [r["open"].eq(1), r["esc"].eq(0), r["count"].eq(0),
                             r["over"].eq(0), r["good"].eq(closes)]
                with m.If(closes):
                    m.d.sync += [r["fresh"].eq(~r["have"] | (r["seq"] != r["last"])),
                                 r["last"].eq(r["seq"]), r["have"].eq(1)]
            with m.Elif(byte == ESC):
                m.d.sync += r["esc"].eq(r["open"])
            with m.Elif(r["open"]):
                m.d.sync += r["esc"].eq(0)
                with m.If(r["count"] == self.frame_bytes):
                    m.d.sync += r["over"].eq(1)
                with m.Else():
                    m.d.comb += crc.valid.eq(1)
                    m.d.sync += r["count"].eq(r["count"] + 1)
                    with m.If(r["count"] == 0):
                        m.d.sync += r["seq"].eq(value)
        with m.Elif(partial & (r["quiet"] == self.timeout)):
            m.d.sync += r["open"].eq(0)
        with m.Elif(partial):
            m.d.sync += r["quiet"].eq(r["quiet"] + 1)
        return r

    def _properties(self, m, dut, ref):
        rst = ResetSignal()
        axi = dut.axi
        was_ready = Signal(init=1)
        m.d.sync += was_ready.eq(dut.rx.ready)
        taken_now = was_ready & ~dut.rx.ready             # the core took a frame
        request = axi.awvalid | axi.wvalid | axi.arvalid
        with m.If(~rst):
            m.d.comb += [
                Assert(taken_now == ref["good"]),
                Assert(~request | (~dut.rx.ready & ref["fresh"] & dut.executing)),
                Assert(~dut.executing | (dut.pending & ref["fresh"])),
                Assert(dut.receiving == ref["partial"]),
                # the invariant that makes the above inductive
                Assert((dut.opened == ref["open"]) & (dut.esc == ref["esc"])
                       & (dut.count == ref["count"]) & (dut.over == ref["over"])
                       & (dut.seq == ref["seq"]) & (dut.quiet == ref["quiet"])
                       & (dut.have_last == ref["have"]) & (dut.last_seq == ref["last"])
                       & (dut.rx_crc.crc == ref["crc"].crc)),
                Assert(~dut.pending | (dut.fresh == ref["fresh"])),
            ]
        wrote = ~rst & axi.awvalid & axi.awready & axi.wready
        repeated = ever(m, ~rst & taken_now & ~ref["fresh"], "repeated")
        timed_out = ever(m, ~rst & ref["partial"] & (ref["quiet"] == self.timeout),
                         "timed_out")
        m.d.comb += [Cover(wrote), Cover(repeated & dut.tx.valid),
                     Cover(dut.nak & ~rst), Cover(timed_out & ~dut.receiving)]
