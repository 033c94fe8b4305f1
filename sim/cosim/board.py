"""A simulated board on a pseudo-terminal: the board top's RTL
(:class:`hdl.rtl.bridge.BridgeTop`) under cocotb, its UART pins wired to a pty, so that
``mba run --backend serial --port /dev/pts/N`` (pyserial's own ``serial.Serial`` on
the pty's device) talks to it as to a board on a cable.

:func:`simulated_board` (in the host's process) builds the board top's Verilog for the
given decoder shapes and runs this module as a cocotb test in a thread; the test
opens the pty, writes its device's name where the host waits for it, and moves bytes
between the pty and cocotbext-uart's models on ``rx`` and ``tx``
(:class:`~.testbench.UartStream`). While the bridge has nothing to do (its
``bridge_busy`` low and no byte on either line for :data:`QUIET_BITS` bit times) the
simulation waits on the pty and simulated time stands still, so a host that thinks
between frames costs no simulated cycles; a frame partly received keeps the bridge
busy, so its timeout runs in simulated time. The board serves any number of host
sessions, one after another, until :func:`simulated_board` ends or no byte comes for
``idle_s`` seconds.

The docs' and tests' way to try the serial backend without a board (``docs/serial.md``).
"""

import contextlib
import json
import os
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["simulated_board", "QUIET_BITS"]

BOARD_ENV = "MBA_BOARD_JOB"
#: Bit times of silence on both lines, with the bridge not busy, after which the
#: simulation waits for the host.
QUIET_BITS = 20
#: Bit times the simulation runs between two looks at the pty (a character's).
CHAR_BITS = 10


def _read(fd):
    try:
        return os.read(fd, 4096)
    except BlockingIOError:
        return b""


def _write(fd, data):
    """Bytes of ``data`` the pty took (none while its buffer is full: nobody reads)."""
    try:
        return os.write(fd, data)
    except BlockingIOError:
        return 0


@contextlib.contextmanager
def simulated_board(shapes, *, build_root, sim="icarus", divisor=8, idle_s=60.0,
                    start_timeout_s=120.0, status_file=None):
    """Run a simulated board of ``shapes`` (one decoder each) while the ``with`` body
    runs; yields the device path of its serial port.

    Parameters
    ----------
    shapes : sequence of DecoderParams
    build_root : path
        Where the Verilog is built (:func:`.closed_loop.build_top`).
    sim : str
        ``icarus`` or ``verilator``.
    divisor : int
        Clock cycles a UART bit (the host's baud rate does not matter on a pty).
    idle_s : float
        The simulation ends by itself after this many seconds without a byte.
    start_timeout_s : float
        How long to wait for the simulation to open its port.
    status_file : path, optional
        Where the simulation writes, each time it starts to wait for the host, a JSON
        object: ``waits`` (how many times it has), ``sim_ns`` (its simulated time).
        A test's way to know what the board did in simulated time, whatever the
        machine's speed.
    """
    from hdl.contract.errors import MbaError
    from . import runner
    from .closed_loop import build_top
    if not hasattr(os, "openpty"):
        raise MbaError("a simulated board needs pseudo-terminals (os.openpty)")
    if not idle_s > 0 or not start_timeout_s > 0:
        raise ValueError(f"idle_s and start_timeout_s must be > 0, not {idle_s!r}, "
                         f"{start_timeout_s!r}")
    built = build_top(sim, list(shapes), build_root=build_root, uart_divisor=divisor)
    with tempfile.TemporaryDirectory(prefix="mba-board-") as tmp:
        job = {"port_file": str(Path(tmp) / "port"), "stop_file": str(Path(tmp) / "stop"),
               "divisor": divisor, "idle_s": idle_s,
               "status_file": None if status_file is None else str(status_file)}
        (Path(tmp) / "job.json").write_text(json.dumps(job))
        ended = []

        def serve():
            try:
                runner.run(built, "sim.cosim.board", test_dir=Path(__file__).parent,
                           extra_env={BOARD_ENV: str(Path(tmp) / "job.json"),
                                      **runner.JOB_LOG_ENV})
            except BaseException as exc:  # noqa: BLE001 - SystemExit from a failed test, too
                ended.append(exc)
            ended.append(None)

        thread = threading.Thread(target=serve, name="mba-simulated-board", daemon=True)
        thread.start()
        port = Path(job["port_file"])
        deadline = time.monotonic() + start_timeout_s
        while not port.exists():
            if ended or time.monotonic() > deadline:
                Path(job["stop_file"]).touch()
                raise MbaError(f"the simulated board did not open its port "
                               f"({'it ended' if ended else f'within {start_timeout_s:g} s'})")
            time.sleep(0.05)
        try:
            yield port.read_text().strip()
        finally:
            Path(job["stop_file"]).touch()
            thread.join()


try:
    import cocotb
except ImportError:  # pragma: no cover
    cocotb = None

if cocotb is not None and os.environ.get(BOARD_ENV):
    @cocotb.test()
    async def board(dut):
        import select
        import tty

        from cocotb.triggers import Timer
        from cocotb.utils import get_sim_time

        from hdl.contract.fileio import atomic_write_text
        from .runner import CLOCK_NS
        from .testbench import DecoderTestbench, UartStream, int_reader
        job = json.loads(Path(os.environ[BOARD_ENV]).read_text())
        master, slave = os.openpty()
        # raw until the host sets its own mode: no echo, no line editing of commands;
        # the slave stays open here, so the master never reads a hang-up between hosts
        tty.setraw(slave)
        os.set_blocking(master, False)
        uart = UartStream(dut, divisor=job["divisor"])
        await DecoderTestbench(dut).start(axi=False, uart=True)
        atomic_write_text(job["port_file"], os.ttyname(slave))
        char = Timer(job["divisor"] * CLOCK_NS * CHAR_BITS, "ns")
        busy = int_reader(dut.bridge_busy)
        stop = Path(job["stop_file"])
        quiet = waits = 0
        out = bytearray()             # bytes for the host that the pty has no room for yet
        last_byte = time.monotonic()
        try:
            while not stop.exists():
                idle = (uart.source.idle() and uart.sink.idle() and uart.sink.empty()
                        and not busy())
                quiet = quiet + CHAR_BITS if idle else 0
                if quiet > QUIET_BITS:
                    if quiet - CHAR_BITS <= QUIET_BITS and job["status_file"]:
                        waits += 1
                        atomic_write_text(job["status_file"], json.dumps(
                            {"waits": waits, "sim_ns": get_sim_time("ns")}))
                    # the bridge waits for the host: wait for it, time stands still
                    ready, _, _ = select.select([master], [], [], 0.1)
                    if not (ready or out) and time.monotonic() - last_byte > job["idle_s"]:
                        break
                else:
                    await char
                data = _read(master)
                if data:
                    uart.source.write_nowait(data)
                    last_byte = time.monotonic()
                if not uart.sink.empty():
                    out += bytes(uart.sink.read_nowait())
                if out:
                    del out[:_write(master, out)]
                    last_byte = time.monotonic()
        finally:
            os.close(master)
            os.close(slave)
