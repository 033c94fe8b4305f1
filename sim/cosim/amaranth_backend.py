"""The ``amaranth`` backend: an :class:`~.decoder.ArmDecoder` in Amaranth's simulator,
reached through real AXI4-Lite transactions.

:class:`AmaranthBus` has the register-bus interface that the firmware's driver uses
(``read``, ``write``, ``wait_idle``): each call runs the simulator just long enough
for one bus transaction, so the same driver code runs here, on the golden model and
on the cocotb backends.
"""

from amaranth import ClockDomain, Module
from amaranth.sim import Simulator

from hdl.contract.errors import MbaError
from hdl.contract.model import clear_cycles, decode_cycles
from hdl.contract.params import DecoderParams
from hdl.rtl.decoder import ArmDecoder

__all__ = ["AmaranthBus"]

CLOCK_PERIOD = 1e-8  # 100 MHz; only the cycle count matters


class AmaranthBus:
    """Register access to an ARM decoder RTL in Amaranth's simulator.

    Parameters
    ----------
    params : DecoderParams
    learning : LearningParams, optional
        Reset values of the learning registers.
    vcd : str, optional
        Write a VCD of the whole session to this path (closed by :meth:`close`).
    dut : wiring.Component, optional
        Simulate this component instead of an ``ArmDecoder(params)``: anything with an
        AXI4-Lite ``s_axil`` port and a ``busy`` output (a
        :class:`~.coprocessor.Coprocessor`, say); ``params`` is then only recorded.

    Attributes
    ----------
    cycles : int
        Clock cycles the bus's transactions and waits have taken so far.
    last_busy : int
        Cycles of the last stretch of ``busy`` that has ended (every cycle counts).
    """

    def __init__(self, params=None, *, learning=None, vcd=None, dut=None):
        self.params = params or DecoderParams()
        if dut is None:
            dut = ArmDecoder(self.params, learning=learning)
        elif learning is not None:
            raise TypeError("learning applies to the default ArmDecoder only, not to a dut")
        self.dut = dut
        top = Module()
        top.submodules.dut = self.dut
        top.domains.sync = self._sync = ClockDomain("sync")
        self.sim = Simulator(top)
        self.sim.add_clock(CLOCK_PERIOD)
        self._job = None
        self.sim.add_testbench(self._bridge, background=True)
        self._vcd = None
        if vcd is not None:
            self._vcd = self.sim.write_vcd(vcd)
            self._vcd.__enter__()
        self.cycles = 0          # clock cycles simulated so far
        self.last_busy = 0       # cycles of the last BUSY stretch that has ended
        self._busy_now = 0
        self.wait_idle()         # the clear that follows reset

    def close(self):
        if self._vcd is not None:
            self._vcd.__exit__(None, None, None)
            self._vcd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _run(self, testbench):
        """Run ``testbench(ctx)`` in the simulator's bridge; return its result."""
        self._job = testbench
        self._result = None
        while self._job is not None:
            self.sim.advance()
        return self._result

    async def _bridge(self, ctx):
        # The one testbench: runs each job handed to it, idles a cycle otherwise.
        while True:
            job = self._job
            if job is None:
                self._count_busy(*(await ctx.tick().sample(self.dut.busy))[2:])
                continue
            self._result = await job(ctx)
            self._job = None

    async def _tick(self, ctx, *sample):
        self.cycles += 1
        busy, *values = (await ctx.tick().sample(self.dut.busy, *sample))[2:]
        self._count_busy(busy)
        return values

    def _count_busy(self, busy):
        """Count the cycles of BUSY stretches (``last_busy``: the last that ended)."""
        if busy:
            self._busy_now += 1
        elif self._busy_now:
            self.last_busy, self._busy_now = self._busy_now, 0

    def write(self, addr, data, strb=0xF):
        """One AXI4-Lite write; returns BRESP (0 OKAY, 2 SLVERR)."""
        axi = self.dut.s_axil

        async def tb(ctx):
            ctx.set(axi.awaddr, addr)
            ctx.set(axi.wdata, data & 0xFFFFFFFF)
            ctx.set(axi.wstrb, strb)
            ctx.set(axi.awvalid, 1)
            ctx.set(axi.wvalid, 1)
            ctx.set(axi.bready, 1)
            while not (await self._tick(ctx, axi.awready))[0]:
                pass
            ctx.set(axi.awvalid, 0)
            ctx.set(axi.wvalid, 0)
            while True:
                bvalid, bresp = await self._tick(ctx, axi.bvalid, axi.bresp)
                if bvalid:
                    break
            ctx.set(axi.bready, 0)
            return bresp

        return self._run(tb)

    def read(self, addr):
        """One AXI4-Lite read; returns ``(data, resp)``."""
        axi = self.dut.s_axil

        async def tb(ctx):
            ctx.set(axi.araddr, addr)
            ctx.set(axi.arvalid, 1)
            ctx.set(axi.rready, 1)
            while not (await self._tick(ctx, axi.arready))[0]:
                pass
            ctx.set(axi.arvalid, 0)
            while True:
                rvalid, rdata, rresp = await self._tick(ctx, axi.rvalid, axi.rdata, axi.rresp)
                if rvalid:
                    break
            ctx.set(axi.rready, 0)
            return rdata, rresp

        return self._run(tb)

    def wait_idle(self):
        """Run until the decoder is not busy (a decode or a clear has finished); a
        design that stays busy far longer than any decode raises MbaError."""
        dut = self.dut
        p = self.params
        # every window's decoder (up to 15) decoding a full table after a clear, in turn
        bound = 16 * (decode_cycles(p, p.neurons) + clear_cycles(p)) + 64

        async def tb(ctx):
            for _ in range(bound):
                if not ctx.get(dut.busy):
                    self._count_busy(0)     # the stretch has ended: seen now
                    return
                await self._tick(ctx)
            raise MbaError(f"the simulated design stayed busy for more than {bound} cycles")

        self._run(tb)

    def reset(self):
        """Pulse the reset signal for one cycle, then wait for the clear that follows."""
        async def tb(ctx):
            ctx.set(self._sync.rst, 1)
            await self._tick(ctx)
            ctx.set(self._sync.rst, 0)

        self._run(tb)
        self.wait_idle()
