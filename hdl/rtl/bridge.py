"""The UART register bridge: commands from a host PC's serial line as AXI4-Lite
transactions on the coprocessor (the protocol, and the host's side, is
:mod:`hdl.contract.bridge`), and :class:`BridgeTop`, the coprocessor behind it.

The paper's system had a MicroBlaze beside the decoders; the CPU is not part of this
design. The bridge sits where the CPU's bus would be, so a host PC runs the firmware's
driver over the serial line (:class:`~hdl.contract.bridge.SerialBus`), and the LEDs
show each decoder's irq and the busy state.
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract.bridge import CMD_READ, CMD_WRITE, COMMAND_TIMEOUT
from .bus import AxiLiteSignature
from .coprocessor import COPRO_ADDR_WIDTH, Coprocessor
from .uart import UartRx, UartTx

__all__ = ["UartBridge", "BridgeTop"]


class UartBridge(wiring.Component):
    """UART commands to AXI4-Lite transactions (module docstring: the protocol).

    Parameters
    ----------
    divisor : int
        Clock cycles per UART bit.
    addr_width : int

    Attributes
    ----------
    rx : In(1)
    tx : Out(1)
    axi : Out(AxiLiteSignature(addr_width))
        The manager port.
    """

    def __init__(self, *, divisor, addr_width=COPRO_ADDR_WIDTH):
        self.divisor = divisor
        self.addr_width = addr_width
        super().__init__({"rx": In(1, init=1), "tx": Out(1, init=1),
                          "axi": Out(AxiLiteSignature(addr_width))})

    def elaborate(self, platform):
        m = Module()
        m.submodules.rx = rx = UartRx(divisor=self.divisor)
        m.submodules.tx = tx = UartTx(divisor=self.divisor)
        m.d.comb += [rx.rx.eq(self.rx), self.tx.eq(tx.tx)]
        axi = self.axi
        is_write = Signal()
        need = Signal(3)          # argument bytes still to come
        args = Signal(48)         # address (16) and data (32), shifted in MSB first
        idle = Signal(range(COMMAND_TIMEOUT))
        reply = Signal(40)        # resp, data; sent MSB first
        nreply = Signal(3)
        m.d.comb += [axi.awaddr.eq(args[32:48]), axi.araddr.eq(args[:16]),
                     axi.wdata.eq(args[:32]), axi.wstrb.eq(0b1111),
                     axi.bready.eq(1), axi.rready.eq(1), tx.data.eq(reply[32:40])]
        with m.FSM():
            with m.State("COMMAND"):
                with m.If(rx.valid & ((rx.data == CMD_WRITE) | (rx.data == CMD_READ))):
                    m.d.sync += [is_write.eq(rx.data == CMD_WRITE),
                                 need.eq(Mux(rx.data == CMD_WRITE, 6, 2)), idle.eq(0)]
                    m.next = "ARGS"
            with m.State("ARGS"):
                with m.If(rx.valid):
                    m.d.sync += [args.eq(Cat(rx.data, args[:40])), need.eq(need - 1),
                                 idle.eq(0)]
                    with m.If(need == 1):
                        m.next = "ISSUE"
                with m.Elif(idle == COMMAND_TIMEOUT - 1):
                    m.next = "COMMAND"
                with m.Else():
                    m.d.sync += idle.eq(idle + 1)
            with m.State("ISSUE"):
                with m.If(is_write):
                    m.d.comb += [axi.awvalid.eq(1), axi.wvalid.eq(1)]
                    with m.If(axi.awready & axi.wready):
                        m.next = "WAIT"
                with m.Else():
                    m.d.comb += axi.arvalid.eq(1)
                    with m.If(axi.arready):
                        m.next = "WAIT"
            with m.State("WAIT"):
                with m.If(is_write & axi.bvalid):
                    m.d.sync += [reply.eq(Cat(C(0, 32), axi.bresp, C(0, 6))), nreply.eq(1)]
                    m.next = "REPLY"
                with m.If(~is_write & axi.rvalid):
                    m.d.sync += [reply.eq(Cat(axi.rdata, axi.rresp, C(0, 6))), nreply.eq(5)]
                    m.next = "REPLY"
            with m.State("REPLY"):
                with m.If(nreply == 0):
                    m.next = "COMMAND"
                with m.Elif(tx.ready):
                    m.d.comb += tx.start.eq(1)
                    m.d.sync += [reply.eq(reply << 8), nreply.eq(nreply - 1)]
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

    Attributes
    ----------
    rx : In(1)
    tx : Out(1)
    led : Out(leds)
    busy : Out(1)
    """

    def __init__(self, *, divisor, decoders=None, learning=None, leds=8):
        self.divisor = divisor
        self.coprocessor = Coprocessor(decoders=decoders, learning=learning)
        self.leds = leds
        super().__init__({"rx": In(1, init=1), "tx": Out(1, init=1), "led": Out(leds),
                          "busy": Out(1)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.bridge = bridge = UartBridge(divisor=self.divisor)
        m.submodules.coprocessor = cop = self.coprocessor
        wiring.connect(m, bridge.axi, cop.s_axil)
        k = min(len(cop.irqs), self.leds - 1)
        m.d.comb += [
            bridge.rx.eq(self.rx), self.tx.eq(bridge.tx), self.busy.eq(cop.busy),
            self.led[:k].eq(cop.irqs[:k]), self.led[-1].eq(cop.busy),
        ]
        return m
