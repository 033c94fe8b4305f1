"""cocotb testbench of one ARM decoder (or of any top with an ``s_axil`` port, ``busy``
and ``irq``): clock, reset, two AXI4-Lite managers, and :class:`BlockingBus`, which
lets the firmware's synchronous driver run against the simulated RTL.

The two managers have the same coroutine interface (``read``, ``write``,
``wait_idle``, ``batch``):

- the testbench's own, cocotbext-axi's ``AxiLiteMaster``: protocol-exact, with idle
  and back-pressure generators; the verification suites use it.
- :class:`RegisterManager`: a hand-written manager for this project's slave (one
  transaction in flight, accepted only in its IDLE state, ``docs/arm-decoder.md``
  section 9): it holds VALID from the request until the response appears, so one
  transaction costs one awaited edge (the response's VALID) instead of one per clock.
  It is a model of the CPU side for the closed loop, where the simulator's cost per
  step is what counts; it is not a general AXI4-Lite manager (a slave that accepts
  in its response state would see the request twice).

The firmware runs in a greenlet (:func:`run_sync`): each register access switches to
the simulator's coroutine, which performs it and switches back, with no thread hop.

The board top (:class:`hdl.rtl.bridge.BridgeTop`: the coprocessor behind the UART
bridge) has no AXI4-Lite port: :class:`UartStream` is a byte stream on its ``rx`` and
``tx`` pins (cocotbext-uart's models), under the host's own
:class:`~hdl.contract.bridge.SerialBus`, as a board's serial port would be.
"""

import logging
import os
import warnings

from cocotb.clock import Clock
from cocotb.triggers import FallingEdge, RisingEdge, Timer
from cocotbext.axi import AxiLiteBus, AxiLiteMaster
from greenlet import getcurrent, greenlet

from firmware.driver import bus_operation

from .runner import CLOCK_ENV, CLOCK_NS, uart_baud

# cocotbext-axi 0.1.28 and cocotbext-uart 0.1.4 still call setimmediatevalue,
# deprecated in cocotb 2.
warnings.filterwarnings("ignore", category=DeprecationWarning,
                        module=r"cocotbext\.(axi|uart)")

__all__ = ["DecoderTestbench", "RegisterManager", "BlockingBus", "UartStream", "run_sync",
           "await_in_simulator", "int_reader", "CLOCK_NS"]


async def run_sync(fn, *args):
    """Run the synchronous ``fn(*args)`` (the firmware) to its end and return its result.

    ``fn`` runs in a greenlet; a :class:`BlockingBus` call inside it switches back here
    with a coroutine to await, and the result (or the exception) goes back to ``fn``.
    """
    main = getcurrent()
    child = greenlet(lambda: ("done", fn(*args)), parent=main)
    req = child.switch()
    while True:
        if child.dead:
            return req[1]
        coro = req
        try:
            res = await coro
        except BaseException as exc:  # noqa: BLE001 - into the firmware, where it was called
            req = child.throw(exc)
        else:
            req = child.switch(res)


def await_in_simulator(coro):
    """From the firmware's greenlet (:func:`run_sync`): await ``coro`` in the
    simulator's coroutine and return its result (or raise its exception)."""
    main = getcurrent().parent
    if main is None:
        raise RuntimeError("a simulated bus is used outside run_sync()")
    return main.switch(coro)


async def run_firmware(dut, body, *, uart_divisor=None):
    """The jobs' test body: start the coprocessor's testbench (clock, reset; the bus
    through :class:`RegisterManager`), then run ``body(bus)`` through :func:`run_sync`
    with ``bus`` a :class:`BlockingBus`, and return its result.

    ``uart_divisor``: the top is the board's (:class:`hdl.rtl.bridge.BridgeTop`, that
    many clock cycles a UART bit), and ``bus`` the host's
    :class:`~hdl.contract.bridge.SerialBus` over a :class:`UartStream` on its pins
    (counting its accesses as :class:`BlockingBus` does).
    """
    tb = DecoderTestbench(dut)
    if uart_divisor is None:
        await tb.start(axi=False)
        bus = BlockingBus(RegisterManager(dut))
    else:
        from hdl.contract.bridge import SerialBus
        from .backends import CountingBus
        stream = UartStream(dut, divisor=uart_divisor)
        await tb.start(axi=False, uart=True)
        bus = CountingBus(SerialBus(stream))
    return await run_sync(body, bus)


async def _wait_not_busy(busy, falling, clock_edge):
    """Wait until ``busy`` is low, and believe a falling edge only at the next clock edge.

    ``busy`` is an OR of registered terms; an event-driven simulator can show it low
    for zero time while they update in the same step (seen on Icarus when a decoder
    that waited for its shared engine takes it over from another). At a rising clock
    edge the values read are those the last cycle settled to, so a glitch is not
    mistaken for idle there.
    """
    while busy.value:
        await falling
        await clock_edge


async def _run_ops(manager, ops):
    """The driver's batch (:func:`~firmware.driver.run_ops`) on a coroutine manager."""
    return [await bus_operation(manager, op) for op in ops]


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

    async def start(self, *, axi=True, uart=False):
        """Start the clock (in C: ``impl="gpi"``, unless the build's wrapper runs it),
        reset, wait for the clear.

        ``axi=False``: no cocotbext-axi manager (a :class:`RegisterManager` drives the
        port instead; two managers must not drive one port). ``uart=True``: the top is
        the board's, with ``rx`` and ``tx`` in place of the AXI4-Lite port (a
        :class:`UartStream` drives ``rx``; make it first).
        """
        if uart and axi:
            raise ValueError("the board top has no AXI4-Lite port: uart=True needs axi=False")
        dut = self.dut
        dut.rst.value = 1
        if not uart:
            for name in ("awvalid", "wvalid", "bready", "arvalid", "rready"):
                getattr(dut, f"s_axil__{name}").value = 0
        if os.environ.get(CLOCK_ENV) != "hdl":       # else the wrapper runs the clock
            Clock(dut.clk, CLOCK_NS, unit="ns", impl="gpi").start()
        await Timer(1, "ns")
        # Build the bus models after the inputs are driven: at t=0 they see X.
        if axi:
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
        await _wait_not_busy(self.dut.busy, FallingEdge(self.dut.busy), RisingEdge(self.dut.clk))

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


def int_reader(handle):
    """A function that reads ``handle`` as an unsigned integer.

    ``int(handle.value)`` builds a ``LogicArray`` first (~1.8 us under Verilator);
    the simulator object's own integer read takes ~0.1 us. It is cocotb's internal
    ``_handle`` (cocotb is pinned): without it, or for a port wider than 32 bits
    (``get_signal_val_long`` is 32-bit), the public path. The ports read here are
    registers driven from reset, never X (the public path would raise on X).
    """
    sim = getattr(handle, "_handle", None)
    fast = getattr(sim, "get_signal_val_long", None)
    if fast is None or len(handle) > 32:
        return lambda: int(handle.value)
    mask = (1 << len(handle)) - 1
    return lambda: fast() & mask


class RegisterManager:
    """The closed loop's manager: one awaited edge per transaction (module docstring).

    Parameters
    ----------
    dut
        cocotb handle of the top, its reset done and its clock running.
    """

    def __init__(self, dut):
        self.dut = dut
        pre = "s_axil__"
        self._aw, self._w = getattr(dut, pre + "awaddr"), getattr(dut, pre + "wdata")
        self._wstrb = getattr(dut, pre + "wstrb")
        self._awvalid, self._wvalid = getattr(dut, pre + "awvalid"), getattr(dut, pre + "wvalid")
        self._ar, self._arvalid = getattr(dut, pre + "araddr"), getattr(dut, pre + "arvalid")
        self._bvalid, self._bresp = getattr(dut, pre + "bvalid"), getattr(dut, pre + "bresp")
        self._rvalid, self._rresp = getattr(dut, pre + "rvalid"), getattr(dut, pre + "rresp")
        self._rdata = getattr(dut, pre + "rdata")
        self._get_rdata, self._get_rresp, self._get_bresp = (
            int_reader(h) for h in (self._rdata, self._rresp, self._bresp))
        # Responses are taken in the cycle they appear.
        getattr(dut, pre + "bready").value = 1
        getattr(dut, pre + "rready").value = 1
        self._b_edge = RisingEdge(self._bvalid)
        self._r_edge = RisingEdge(self._rvalid)
        self._idle_edge = FallingEdge(dut.busy)
        self._clk_edge = RisingEdge(dut.clk)

    async def read(self, addr):
        """``(data, resp)`` of one read."""
        self._ar.value = addr
        self._arvalid.value = 1
        await self._r_edge
        self._arvalid.value = 0
        return self._get_rdata(), self._get_rresp()

    async def write(self, addr, data, strb=0xF):
        """``resp`` of one write."""
        self._aw.value = addr
        self._w.value = data & 0xFFFFFFFF
        self._wstrb.value = strb
        self._awvalid.value = 1
        self._wvalid.value = 1
        await self._b_edge
        self._awvalid.value = 0
        self._wvalid.value = 0
        return self._get_bresp()

    async def wait_idle(self):
        """Return once BUSY is low: one edge to wait on, never a poll."""
        await _wait_not_busy(self.dut.busy, self._idle_edge, self._clk_edge)

    async def batch(self, ops):
        return await _run_ops(self, ops)


class _TestbenchManager:
    """:class:`DecoderTestbench`'s cocotbext-axi manager in the managers' interface."""

    def __init__(self, tb):
        self.read = tb.read_resp
        self.write = tb.write_resp
        self.wait_idle = tb.wait_idle

    async def batch(self, ops):
        return await _run_ops(self, ops)


class BlockingBus:
    """The register-bus interface of the firmware's driver over a coroutine manager.

    Use it only from a function run through :func:`run_sync`.

    Parameters
    ----------
    manager : DecoderTestbench or RegisterManager
        Who performs the transactions: the testbench's cocotbext-axi manager, or the
        closed loop's :class:`RegisterManager`.
    """

    def __init__(self, manager):
        self.manager = _TestbenchManager(manager) if isinstance(manager, DecoderTestbench) \
            else manager
        self._tb = manager if isinstance(manager, DecoderTestbench) else None
        self.accesses = 0

    def read(self, addr):
        self.accesses += 1
        return await_in_simulator(self.manager.read(addr))

    def write(self, addr, data, strb=0xF):
        self.accesses += 1
        return await_in_simulator(self.manager.write(addr, data, strb))

    def wait_idle(self):
        await_in_simulator(self.manager.wait_idle())

    def batch(self, ops):
        """Run a list of operations in one visit to the simulator (``firmware.driver``)."""
        self.accesses += sum(op[0] != "wait" for op in ops)
        return await_in_simulator(self.manager.batch(ops))

    def reset(self):
        if self._tb is None:
            raise RuntimeError("reset needs the DecoderTestbench")
        await_in_simulator(self._tb.reset())


class UartStream:
    """A byte stream on the board top's UART pins, for
    :class:`~hdl.contract.bridge.SerialBus`: ``write(data)`` sends the bytes on ``rx``
    (cocotbext-uart's ``UartSource``), ``read(n)`` returns the next ``n`` bytes from
    ``tx`` (its ``UartSink``), fewer if the line stays quiet for ``timeout_bits`` bit
    times after the last byte was sent. Use it only from a function run through
    :func:`run_sync`; make it before the testbench starts (it drives ``rx`` idle).

    Parameters
    ----------
    dut
        cocotb handle of the board top (``rx``, ``tx``).
    divisor : int
        Clock cycles a bit, as the RTL was built (:func:`.runner.uart_baud`).
    timeout_bits : int
        A reply starts once the bridge has executed the frame (about 14 clock cycles a
        read, 1,200 for the longest frame, and the decodes it waits for): this many bit
        times of silence mean that none will.
    baud_ratio : float
        The host's bit rate over the board's: 1, or a mismatch (a fault the tests
        inject, :mod:`.faults`).
    """

    def __init__(self, dut, *, divisor, timeout_bits=400, baud_ratio=1.0):
        from cocotbext.uart import UartSink, UartSource
        if not isinstance(timeout_bits, int) or timeout_bits < 20:
            raise ValueError(f"timeout_bits must be an integer >= 20 (two bytes), "
                             f"not {timeout_bits!r}")
        if not 0.1 <= baud_ratio <= 10:
            raise ValueError(f"baud_ratio must be in [0.1, 10], not {baud_ratio!r}")
        baud = uart_baud(divisor) * baud_ratio
        # The models log each byte at INFO, and their banner at start-up.
        for pin in (dut.rx, dut.tx):
            logging.getLogger(f"cocotb.{pin._path}").setLevel(logging.WARNING)
        self.source = UartSource(dut.rx, baud=baud, bits=8, stop_bits=1)
        self.sink = UartSink(dut.tx, baud=baud, bits=8, stop_bits=1)
        self.timeout_ns = timeout_bits * divisor * CLOCK_NS

    def write(self, data):
        # Queued only: the simulator sends it while the next read waits.
        self.source.write_nowait(data)

    def read(self, n):
        return await_in_simulator(self._read(n))

    async def _read(self, n):
        await self.source.wait()          # the command is out
        got = bytearray()
        while len(got) < n:
            if self.sink.empty():
                await self.sink.wait(self.timeout_ns, "ns")
                if self.sink.empty():
                    break
            got += self.sink.read_nowait(min(n - len(got), self.sink.count()))
        return bytes(got)
