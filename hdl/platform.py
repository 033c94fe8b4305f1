"""FPGA targets: an Amaranth platform for an xc2v2000 board, a board top that lets a
host PC drive the coprocessor over a serial line, and the ISE build plan.

The paper's system had a MicroBlaze beside the decoders; the CPU is not part of this
design. The board top puts a small UART register bridge (:class:`UartBridge`) where
the CPU's bus would be, so a host PC runs the firmware's driver over the serial line
(:class:`~.contract.bridge.SerialBus`), and the LEDs show each decoder's irq and the busy state.

The bridge's protocol and :class:`SerialBus` are in :mod:`hdl.contract.bridge` (no
Amaranth: the host side); the default rate is 115,200 baud.

Platforms (:data:`PLATFORMS`): ``xc2v2000`` (:class:`XC2V2000Platform`, a Virtex-II
xc2v2000-4ff896 carrier) and ``atlys`` (amaranth-boards' Digilent Atlys, Spartan-6
xc6slx45), the same top retargeted to show that the platform layer is real.
"""

from amaranth import *
from amaranth.build import Attrs, Clock, Pins, PinsN, Resource, ResourceError
from amaranth.lib import io, wiring
from amaranth.lib.wiring import In, Out
from amaranth.vendor import XilinxPlatform
from amaranth_boards.resources import LEDResources, SwitchResources, UARTResource

from .contract.bridge import CMD_READ, CMD_WRITE, COMMAND_TIMEOUT
from .contract.errors import MbaError
from .bus import AxiLiteSignature
from .coprocessor import COPRO_ADDR_WIDTH, Coprocessor

__all__ = ["XC2V2000Platform", "PLATFORMS", "UartRx", "UartTx", "UartBridge", "BridgeTop",
           "BoardTop", "build_plan", "get_platform"]



class XC2V2000Platform(XilinxPlatform):
    """A Virtex-II xc2v2000 carrier board: speed grade -4, FF896 package.

    The paper does not name its board, and no schematic is at hand, so the pin
    locations below are placeholders on the FF896 ball grid: check them against the
    carrier's schematic (or its UCF) before a bitstream goes onto hardware. What the
    board needs: one oscillator (50 MHz here) on a global clock pin, an active-low
    reset button, a UART (through an RS-232 transceiver) and eight LEDs. ISE is the
    toolchain (Amaranth selects it for the ``virtex2`` family).
    """

    device = "xc2v2000"
    package = "ff896"
    speed = "4"
    default_clk = "clk50"
    default_rst = "rst"
    resources = [
        Resource("clk50", 0, Pins("AH15", dir="i"), Clock(50e6), Attrs(IOSTANDARD="LVCMOS33")),
        Resource("rst", 0, PinsN("AJ28", dir="i"), Attrs(IOSTANDARD="LVCMOS33")),
        UARTResource(0, rx="AK28", tx="AK29", attrs=Attrs(IOSTANDARD="LVCMOS33")),
        *LEDResources(pins="AC3 AC4 AD1 AD2 AE3 AE4 AF1 AF2",
                      attrs=Attrs(IOSTANDARD="LVCMOS33")),
        *SwitchResources(pins="AG3 AG4 AH1 AH2", attrs=Attrs(IOSTANDARD="LVCMOS33")),
    ]
    connectors = []


def _atlys():
    from amaranth_boards.atlys import AtlysPlatform
    return AtlysPlatform


#: ``--platform`` names: a factory of the platform class each.
PLATFORMS = {
    "xc2v2000": lambda: XC2V2000Platform,
    "atlys": _atlys,
}


def get_platform(name):
    """An instance of the platform called ``name``; MbaError when there is none."""
    if name not in PLATFORMS:
        raise MbaError(f"unknown platform {name!r}: choose one of {', '.join(PLATFORMS)}")
    return PLATFORMS[name]()()


# ------------------------------------------------------------------------------ UART
class UartRx(wiring.Component):
    """8N1 receiver: ``divisor`` clock cycles per bit, each bit sampled in its middle.

    Attributes
    ----------
    rx : In(1)
        The line (idle high); synchronised here.
    data : Out(8)
    valid : Out(1)
        One cycle with each received byte (a byte whose stop bit is low is dropped).
    """

    def __init__(self, *, divisor):
        if not isinstance(divisor, int) or divisor < 4:
            raise TypeError(f"divisor must be an integer >= 4, not {divisor!r}")
        self.divisor = divisor
        super().__init__({"rx": In(1, init=1), "data": Out(8), "valid": Out(1)})

    def elaborate(self, platform):
        m = Module()
        d = self.divisor
        sync1 = Signal(init=1)
        line = Signal(init=1)
        m.d.sync += [sync1.eq(self.rx), line.eq(sync1)]
        timer = Signal(range(d + d // 2 + 1))
        bits = Signal(4)
        shift = Signal(8)
        with m.FSM():
            with m.State("IDLE"):
                with m.If(~line):
                    m.d.sync += [timer.eq(d + d // 2 - 1), bits.eq(0)]
                    m.next = "DATA"
            with m.State("DATA"):
                with m.If(timer != 0):
                    m.d.sync += timer.eq(timer - 1)
                with m.Else():
                    m.d.sync += [shift.eq(Cat(shift[1:], line)), bits.eq(bits + 1),
                                 timer.eq(d - 1)]
                    with m.If(bits == 7):
                        m.next = "STOP"
            with m.State("STOP"):
                with m.If(timer != 0):
                    m.d.sync += timer.eq(timer - 1)
                with m.Else():
                    m.d.comb += [self.valid.eq(line), self.data.eq(shift)]
                    m.next = "IDLE"
        return m


class UartTx(wiring.Component):
    """8N1 transmitter.

    Attributes
    ----------
    tx : Out(1)
    data : In(8)
    start : In(1)
        Send ``data`` (taken when ``ready``).
    ready : Out(1)
    """

    def __init__(self, *, divisor):
        if not isinstance(divisor, int) or divisor < 4:
            raise TypeError(f"divisor must be an integer >= 4, not {divisor!r}")
        self.divisor = divisor
        super().__init__({"tx": Out(1, init=1), "data": In(8), "start": In(1),
                          "ready": Out(1)})

    def elaborate(self, platform):
        m = Module()
        d = self.divisor
        timer = Signal(range(d))
        frame = Signal(10, init=0x3FF)   # stop, data, start, shifted out LSB first
        left = Signal(range(11))
        m.d.comb += [self.tx.eq(frame[0]), self.ready.eq(left == 0)]
        with m.If(left == 0):
            with m.If(self.start):
                m.d.sync += [frame.eq(Cat(C(0, 1), self.data, C(1, 1))), left.eq(10),
                             timer.eq(d - 1)]
        with m.Elif(timer != 0):
            m.d.sync += timer.eq(timer - 1)
        with m.Else():
            m.d.sync += [frame.eq(Cat(frame[1:], C(1, 1))), left.eq(left - 1),
                         timer.eq(d - 1)]
        return m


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


class BoardTop(Elaboratable):
    """The board top: :class:`BridgeTop` on a platform's ``uart`` 0 and ``led`` pins.

    Parameters
    ----------
    decoders, learning
        As for :class:`~.coprocessor.Coprocessor`.
    baud : int
        UART bit rate.
    """

    def __init__(self, *, decoders=None, learning=None, baud=115200):
        self.decoders = decoders
        self.learning = learning
        self.baud = baud

    def elaborate(self, platform):
        m = Module()
        freq = platform.default_clk_frequency
        divisor = round(freq / self.baud)
        if divisor < 4 or abs(freq / divisor - self.baud) > 0.02 * self.baud:
            raise MbaError(f"a {freq / 1e6:g} MHz clock cannot make {self.baud} baud "
                           f"within 2%")
        leds = []
        while True:
            try:
                port = platform.request("led", len(leds), dir="-")
            except ResourceError:
                break
            leds.append(io.Buffer("o", port))
            m.submodules[f"led{len(leds) - 1}"] = leds[-1]
        if not leds:
            raise MbaError(f"platform {type(platform).__name__} has no LEDs")
        uart = platform.request("uart", 0, dir={"rx": "-", "tx": "-"})
        m.submodules.uart_rx = rx = io.Buffer("i", uart.rx)
        m.submodules.uart_tx = tx = io.Buffer("o", uart.tx)
        m.submodules.top = top = BridgeTop(divisor=divisor, decoders=self.decoders,
                                           learning=self.learning, leds=len(leds))
        m.d.comb += [top.rx.eq(rx.i), tx.o.eq(top.tx)]
        m.d.comb += [led.o.eq(top.led[i]) for i, led in enumerate(leds)]
        return m


def build_plan(platform_name, out_dir, *, decoders=None, learning=None, baud=115200,
               name="mba_top"):
    """Write the build plan of the board top for ``platform_name`` into ``out_dir``
    (ISE for both platforms: Verilog, UCF, XST script, project file and build script;
    the tools are not run). Returns the list of files written."""
    from pathlib import Path
    platform = get_platform(platform_name)
    top = BoardTop(decoders=decoders, learning=learning, baud=baud)
    plan = platform.build(top, name=name, do_build=False)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plan.extract(str(out))
    return sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
