"""Bus interface: an AXI4-Lite slave in front of the decoder's register file.

The slave turns each AXI4-Lite transaction into one request on a simple internal
register bus (:data:`RegisterBusSignature`) and waits for its acknowledgement; one
transaction is in flight at a time. When a write (address and data) and a read are
both waiting, the one that was not served last goes first, so that neither channel
starves the other: a request waits for at most one transaction of the other channel
(``hdl/formal/bus.py`` proves the bound). A request's ``err`` becomes SLVERR
(``resp = 0b10``).
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["AxiLiteSignature", "RegisterBusSignature", "AxiLiteSlave", "OKAY", "SLVERR"]

OKAY = 0b00
SLVERR = 0b10


class AxiLiteSignature(wiring.Signature):
    """AXI4-Lite, 32-bit data, from the manager's side (a slave port is ``In(...)``)."""

    def __init__(self, addr_width):
        if not isinstance(addr_width, int) or not 2 <= addr_width <= 32:
            raise TypeError(f"addr_width must be an integer in 2..32, not {addr_width!r}")
        self.addr_width = addr_width
        super().__init__({
            "awaddr": Out(addr_width), "awprot": Out(3), "awvalid": Out(1), "awready": In(1),
            "wdata": Out(32), "wstrb": Out(4), "wvalid": Out(1), "wready": In(1),
            "bresp": In(2), "bvalid": In(1), "bready": Out(1),
            "araddr": Out(addr_width), "arprot": Out(3), "arvalid": Out(1), "arready": In(1),
            "rdata": In(32), "rresp": In(2), "rvalid": In(1), "rready": Out(1),
        })


class RegisterBusSignature(wiring.Signature):
    """Internal register bus, from the requester's side.

    ``valid`` stays high, with ``addr``, ``write``, ``wdata`` and ``wstrb`` steady,
    until the cycle in which ``ack`` is high; ``rdata`` and ``err`` are valid then.
    """

    def __init__(self, addr_width):
        super().__init__({
            "valid": Out(1), "write": Out(1), "addr": Out(addr_width),
            "wdata": Out(32), "wstrb": Out(4),
            "ack": In(1), "rdata": In(32), "err": In(1),
        })


class AxiLiteSlave(wiring.Component):
    """AXI4-Lite slave to register-bus bridge.

    Parameters
    ----------
    addr_width : int
        Bits of the byte address.

    Attributes
    ----------
    axi : In(AxiLiteSignature)
    reg : Out(RegisterBusSignature)
    """

    def __init__(self, *, addr_width):
        self.addr_width = addr_width
        super().__init__({
            "axi": In(AxiLiteSignature(addr_width)),
            "reg": Out(RegisterBusSignature(addr_width)),
        })

    def elaborate(self, platform):
        m = Module()
        axi, reg = self.axi, self.reg
        resp = Signal(2)
        rdata = Signal(32)
        # Which channel goes first when both are waiting: the one not served last.
        read_first = Signal()
        write_waiting = axi.awvalid & axi.wvalid
        # The response fields are valid only with their VALID; driving them from the
        # response registers at all times costs no logic.
        m.d.comb += [axi.bresp.eq(resp), axi.rresp.eq(resp), axi.rdata.eq(rdata)]
        with m.FSM():
            with m.State("IDLE"):
                with m.If(write_waiting & ~(axi.arvalid & read_first)):
                    m.d.comb += [axi.awready.eq(1), axi.wready.eq(1)]
                    m.d.sync += [reg.addr.eq(axi.awaddr), reg.wdata.eq(axi.wdata),
                                 reg.wstrb.eq(axi.wstrb), reg.write.eq(1), read_first.eq(1)]
                    m.next = "REQ"
                with m.Elif(axi.arvalid):
                    m.d.comb += axi.arready.eq(1)
                    m.d.sync += [reg.addr.eq(axi.araddr), reg.write.eq(0), read_first.eq(0)]
                    m.next = "REQ"
            with m.State("REQ"):
                m.d.comb += reg.valid.eq(1)
                with m.If(reg.ack):
                    m.d.sync += [resp.eq(Mux(reg.err, SLVERR, OKAY)), rdata.eq(reg.rdata)]
                    with m.If(reg.write):
                        m.next = "BRESP"
                    with m.Else():
                        m.next = "RRESP"
            with m.State("BRESP"):
                m.d.comb += axi.bvalid.eq(1)
                with m.If(axi.bready):
                    m.next = "IDLE"
            with m.State("RRESP"):
                m.d.comb += axi.rvalid.eq(1)
                with m.If(axi.rready):
                    m.next = "IDLE"
        return m
