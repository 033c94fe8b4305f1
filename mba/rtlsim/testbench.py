"""cocotb testbench of one ARM decoder (or of any top with an ``s_axil`` port, ``busy``
and ``irq``): clock, reset, AXI4-Lite manager, and :class:`BlockingBus`, the bridge
that lets the firmware's synchronous driver run against the simulated RTL.

The firmware runs in a cocotb bridge thread (:func:`cocotb.task.bridge`); each of its
register accesses resumes a coroutine on the simulator side
(:func:`cocotb.task.resume`) that performs the AXI4-Lite transaction.
"""

import logging
import warnings

from cocotb.clock import Clock
from cocotb.task import bridge, resume
from cocotb.triggers import FallingEdge, RisingEdge, Timer
from cocotbext.axi import AxiLiteBus, AxiLiteMaster

# cocotbext-axi 0.1.28 still calls setimmediatevalue, deprecated in cocotb 2.
warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"cocotbext\.axi")

__all__ = ["DecoderTestbench", "BlockingBus", "bridge"]

CLOCK_NS = 10


class DecoderTestbench:
    """Owns the clock, the reset and the AXI4-Lite manager of one DUT.

    Parameters
    ----------
    dut
        cocotb handle of the top: ``clk``, ``rst``, ``s_axil__*``, ``busy``, ``irq``.
    """

    def __init__(self, dut):
        self.dut = dut
        # One INFO line per access costs ~100 us: keep the bus models quiet.
        for name in ("cocotb.axi_regs", "cocotbext.axi", f"cocotb.{dut._name}"):
            logging.getLogger(name).setLevel(logging.WARNING)
        self.axi = None

    async def start(self):
        """Start the clock (in C: ``impl="gpi"``), reset, wait for the clear."""
        dut = self.dut
        dut.rst.value = 1
        for name in ("awvalid", "wvalid", "bready", "arvalid", "rready"):
            getattr(dut, f"s_axil__{name}").value = 0
        Clock(dut.clk, CLOCK_NS, unit="ns", impl="gpi").start()
        await Timer(1, "ns")
        # Build the bus models after the inputs are driven: at t=0 they see X.
        self.axi = AxiLiteMaster(AxiLiteBus.from_prefix(dut, "s_axil", bus_separator="__"),
                                 dut.clk, dut.rst)
        await self.reset()

    async def reset(self, cycles=2):
        dut = self.dut
        dut.rst.value = 1
        for _ in range(cycles):
            await RisingEdge(dut.clk)
        dut.rst.value = 0
        await RisingEdge(dut.clk)
        await self.wait_idle()

    async def wait_idle(self):
        """Return once BUSY is low: one edge to wait on, never a poll."""
        if self.dut.busy.value:
            await FallingEdge(self.dut.busy)

    async def read(self, addr):
        r = await self.axi.read_dword(addr)
        return r

    async def read_resp(self, addr):
        """``(data, resp)`` of one read, resp as an integer (0 OKAY, 2 SLVERR)."""
        resp = await self.axi.read(addr, 4)
        return int.from_bytes(resp.data, "little"), int(resp.resp)

    async def write_resp(self, addr, data, strb=0xF):
        """``resp`` of one write."""
        data = (data & 0xFFFFFFFF).to_bytes(4, "little")
        if strb == 0xF:
            resp = await self.axi.write(addr, data)
            return int(resp.resp)
        return await self._write_strobed(addr, data, strb)

    async def _write_strobed(self, addr, data, strb):
        # cocotbext-axi derives WSTRB from the byte span: write the low bytes only.
        n = {0b0001: 1, 0b0011: 2, 0b0111: 3}.get(strb)
        if n is None:
            raise ValueError(f"unsupported strobe pattern {strb:#06b}")
        resp = await self.axi.write(addr, data[:n])
        return int(resp.resp)


class BlockingBus:
    """The register-bus interface of the firmware's driver over a :class:`DecoderTestbench`.

    Use it only from a function run through :func:`cocotb.task.bridge`.
    """

    def __init__(self, tb):
        self.tb = tb
        self.accesses = 0
        self._read = resume(tb.read_resp)
        self._write = resume(tb.write_resp)
        self._wait = resume(tb.wait_idle)

    def read(self, addr):
        self.accesses += 1
        return self._read(addr)

    def write(self, addr, data, strb=0xF):
        self.accesses += 1
        return self._write(addr, data, strb)

    def wait_idle(self):
        self._wait()

    def reset(self):
        resume(self.tb.reset)()
