"""Properties of the AXI4-Lite slave (:class:`~hdl.rtl.bus.AxiLiteSlave`)."""

from amaranth import *
from amaranth.hdl import Assert, Assume, Cover
from amaranth.hdl._ast import AnySeq, Initial
from amaranth.lib import wiring

from ..rtl.bus import SLVERR, AxiLiteSlave
from .harness import ever, held_until_ready

__all__ = ["AxiLiteSlaveProperties"]


class AxiLiteSlaveProperties(wiring.Component):
    """The AXI4-Lite slave (:class:`~.bus.AxiLiteSlave`) between a free AXI4-Lite manager
    and a free register bus.

    Assumed of the environment: reset in the first cycle; a manager that follows the
    AXI handshake rules (a VALID stays high with its payload steady until READY); a
    register bus that acknowledges only a request, within ``ack_within`` cycles; a
    manager that takes a response within ``ready_within`` cycles.

    Asserted:

    - one response per accepted request, and a response only after a request: at most
      one transaction is outstanding, BVALID only for an accepted write and RVALID only
      for an accepted read;
    - BVALID and RVALID, with their BRESP / RRESP / RDATA, are held until READY;
    - the response is SLVERR exactly when the register bus answered ``err``;
    - the register-bus request holds its address, direction and data until ``ack``;
    - every request is accepted within :attr:`accept_bound` cycles, whatever the other
      channel does (a manager that issues writes back to back cannot starve a read,
      nor reads a write).
    """

    def __init__(self, *, addr_width=4, ack_within=3, ready_within=3):
        self.addr_width = addr_width
        self.ack_within = ack_within
        self.ready_within = ready_within
        # A request waits for the transaction in flight and at most one of the other
        # channel: each is accept + request until ack + response until ready.
        one = 1 + ack_within + 1 + ready_within
        #: Cycles within which a waiting request is accepted.
        self.accept_bound = 2 * one + 1
        super().__init__({})

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = dut = AxiLiteSlave(addr_width=self.addr_width)
        axi, reg = dut.axi, dut.reg
        # The manager's outputs and the register bus's answers are free.
        for port in (axi.awaddr, axi.awprot, axi.awvalid, axi.wdata, axi.wstrb, axi.wvalid,
                     axi.bready, axi.araddr, axi.arprot, axi.arvalid, axi.rready,
                     reg.ack, reg.rdata, reg.err):
            m.d.comb += port.eq(AnySeq(port.shape()))
        rst = ResetSignal()
        m.d.comb += Assume(rst == Initial())

        # ------------------------------------------------------------ environment
        for waiting, steady in (
                held_until_ready(m, axi.awvalid, axi.awready, [axi.awaddr], "aw"),
                held_until_ready(m, axi.wvalid, axi.wready, [axi.wdata, axi.wstrb], "w"),
                held_until_ready(m, axi.arvalid, axi.arready, [axi.araddr], "ar")):
            with m.If(~rst & waiting):
                m.d.comb += Assume(steady)
        m.d.comb += Assume(~reg.ack | reg.valid)
        req_age = Signal(range(self.ack_within + 2))
        m.d.sync += req_age.eq(Mux(reg.valid & ~reg.ack, req_age + 1, 0))
        m.d.comb += Assume(req_age < self.ack_within)
        b_age = Signal(range(self.ready_within + 2))
        r_age = Signal(range(self.ready_within + 2))
        m.d.sync += [b_age.eq(Mux(axi.bvalid & ~axi.bready, b_age + 1, 0)),
                     r_age.eq(Mux(axi.rvalid & ~axi.rready, r_age + 1, 0))]
        m.d.comb += Assume((b_age < self.ready_within) & (r_age < self.ready_within))

        # ------------------------------------------------------------ the slave
        w_acc = axi.awvalid & axi.awready
        r_acc = axi.arvalid & axi.arready
        m.d.comb += Assert(axi.awready == axi.wready)     # address and data together
        m.d.comb += Assert(~(w_acc & r_acc))
        w_out = Signal()                                  # an accepted write, unanswered
        r_out = Signal()
        with m.If(w_acc):
            m.d.sync += w_out.eq(1)
        with m.Elif(axi.bvalid & axi.bready):
            m.d.sync += w_out.eq(0)
        with m.If(r_acc):
            m.d.sync += r_out.eq(1)
        with m.Elif(axi.rvalid & axi.rready):
            m.d.sync += r_out.eq(0)
        m.d.comb += [
            Assert(~(w_out & r_out)),
            Assert(~axi.bvalid | w_out),
            Assert(~axi.rvalid | r_out),
            Assert(~((w_out | r_out) & (axi.awready | axi.arready))),
            Assert(~(axi.bvalid & axi.rvalid)),
            # the slave is busy exactly while a transaction is outstanding (inductive)
            Assert((w_out | r_out) == (reg.valid | axi.bvalid | axi.rvalid)),
        ]
        for waiting, steady in (
                held_until_ready(m, axi.bvalid, axi.bready, [axi.bresp], "b"),
                held_until_ready(m, axi.rvalid, axi.rready, [axi.rresp, axi.rdata], "r")):
            with m.If(~rst & waiting):
                m.d.comb += Assert(steady)
        # The response says what the register bus answered.
        answered = Signal(2)
        answered_data = Signal(32)
        with m.If(reg.valid & reg.ack):
            m.d.sync += [answered.eq(Mux(reg.err, SLVERR, 0)), answered_data.eq(reg.rdata)]
        with m.If(axi.bvalid):
            m.d.comb += Assert(axi.bresp == answered)
        with m.If(axi.rvalid):
            m.d.comb += Assert((axi.rresp == answered) & (axi.rdata == answered_data))
        # A register-bus request is steady until its ack, and carries what was accepted.
        waiting, steady = held_until_ready(m, reg.valid, reg.ack,
                                [reg.addr, reg.write, reg.wdata, reg.wstrb], "req")
        with m.If(~rst & waiting):
            m.d.comb += Assert(steady)
        with m.If(reg.valid):
            m.d.comb += Assert(reg.write == w_out)
        # Bounded acceptance, whatever the other channel does.
        w_age = Signal(range(self.accept_bound + 2))
        a_age = Signal(range(self.accept_bound + 2))
        m.d.sync += [w_age.eq(Mux(axi.awvalid & axi.wvalid & ~axi.awready, w_age + 1, 0)),
                     a_age.eq(Mux(axi.arvalid & ~axi.arready, a_age + 1, 0))]
        m.d.comb += [Assert(w_age <= self.accept_bound), Assert(a_age <= self.accept_bound)]

        # ------------------------------------------------------------ not vacuous
        # A read accepted while the manager kept a write waiting the whole time, and
        # then the write: the other channel is served too.
        read_past_write = ever(m, r_acc & axi.awvalid & axi.wvalid, "read_past_write")
        m.d.comb += [
            Cover(axi.bvalid & axi.bready & (axi.bresp == SLVERR)),
            Cover(axi.rvalid & axi.rready & (axi.rresp == 0)),
            Cover(read_past_write & w_acc),
            # a write that waited longer than one whole transaction of the other channel
            Cover(w_acc & (w_age > 1 + self.ack_within + self.ready_within + 1)),
            Cover(r_acc & (a_age > 1 + self.ack_within + self.ready_within + 1)),
        ]
        return m
