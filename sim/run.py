"""``mba run``: one closed-loop run of the whole agent, on any decoder backend.

The world and the firmware always run in the same process as the decoders' bus: here
for the ``model`` and ``amaranth`` backends, inside a cocotb simulation of the
coprocessor's Verilog for ``icarus`` and ``verilator`` (:mod:`sim.cosim.closed_loop`,
which calls :func:`sim.loop.run_with_agent` there; with ``uart_divisor``, of the board
top behind its UART bridge), and here again for ``serial``: a board's coprocessor on a
serial port, driven over the UART bridge's protocol (:class:`hdl.contract.bridge.SerialBus`)
after :func:`firmware.agent.open_coprocessor` has checked what answers
(``docs/serial.md``). Outputs, in the run directory:

``summary.json``  scenario, backend, seed, task, agent (the declaration's name),
                  reached_goal, steps, bumps, path_length_cm, min_clearance_cm,
                  final_goal_distance_cm, categories (neurons per module),
                  decoder_trace_sha256, wall_s, steps_per_s, and the decoder cycles
                  and bus accesses per step; on icarus and verilator also
                  verilog_sha256 (of ``mba verilog --top coprocessor``'s file for the
                  agent; of the board top's with ``uart_divisor``, also given),
                  simulated_verilog and simulated_sha256 (what was compiled); on
                  serial also port and baud
``trace.csv``     one row per step: pose, wheel angle, the eight readings, each
                  module's y, reward and active count
``trajectory.png`` the track in the style of the paper's Fig. 8
"""

from __future__ import annotations

from pathlib import Path

from firmware.agent import Agent, open_coprocessor
from firmware.checkpoint import load_checkpoint
from hdl.contract.bridge import DEFAULT_BAUD, SerialBus
from hdl.contract.errors import MbaError
from .cosim.backends import RUN_BACKENDS, CountingBus, open_buses
from .loop import agent_config, agent_modules, agent_shapes, load_agent_state, run_with_agent

__all__ = ["run", "check_board_options", "open_serial", "REPLY_TIMEOUT_S"]

#: Seconds of silence after which a frame's reply is given up for lost, and the frame
#: sent again (a reply of the longest frame takes 37 ms at 115,200 baud; a simulated
#: board on Icarus takes up to half a second to take in such a frame).
REPLY_TIMEOUT_S = 1.0
#: The backends that simulate the coprocessor's Verilog under cocotb.
COCOTB_BACKENDS = ("icarus", "verilator")


def run(scenario, backend="model", *, seed=0, checkpoint=None, config=None, agent=None,
        steps=None, learn=True, waves=False, out_dir="runs/run", progress=True,
        build_dir=None, rewrite="proven", port=None, baud=None, uart_divisor=None):
    """One closed-loop run; returns the summary dict (see the module docstring).

    ``agent``: the declaration (a built-in name, a file or a Declaration; default the
    checkpoint's, else the paper's). ``rewrite``: the Verilog the cocotb backends
    simulate (:data:`hdl.flow.verilog.REWRITES`; the default, ``proven``, is equivalent to
    ``mba verilog``'s by a yosys proof). ``port`` and ``baud``: the board's serial port
    (a device, or any URL of ``serial.serial_for_url``) and bit rate (default
    :data:`~hdl.contract.bridge.DEFAULT_BAUD`) for ``backend="serial"``.
    ``uart_divisor``: on icarus or verilator, simulate the board top instead and run
    over its UART bridge, that many clock cycles a bit."""
    if backend not in RUN_BACKENDS:
        raise MbaError(f"unknown backend {backend!r}: choose one of {', '.join(RUN_BACKENDS)}")
    check_board_options(backend, port=port, baud=baud, waves=waves, uart_divisor=uart_divisor)
    if checkpoint is not None and not Path(checkpoint).exists():
        raise MbaError(f"checkpoint {checkpoint} does not exist")
    ck = None if checkpoint is None else load_checkpoint(checkpoint)     # read once
    decl = agent_modules(agent, ck)
    cfg = agent_config(ck, config)
    shapes = agent_shapes(cfg, decl)
    if backend in COCOTB_BACKENDS or backend == "serial":
        # the agent set up on the model first: a mismatch of the declaration, the
        # configuration and the checkpoint is one line before any build, or before
        # anything goes to a board
        probe = Agent(open_buses("model", shapes), cfg, decl)
        if ck is not None:
            load_agent_state(probe, ck)
    if backend == "serial":
        return _run_on_board(port, baud or DEFAULT_BAUD, shapes, cfg, decl, ck, scenario,
                             seed=seed, steps=steps, learn=learn, out_dir=out_dir,
                             progress=progress)
    if backend in COCOTB_BACKENDS:
        from .cosim.closed_loop import run_job
        return run_job(backend, scenario, seed=seed, checkpoint=checkpoint, config=config,
                       agent=decl, shapes=shapes, steps=steps, learn=learn, waves=waves,
                       out_dir=out_dir, build_dir=build_dir, rewrite=rewrite,
                       uart_divisor=uart_divisor)
    buses = [CountingBus(b) for b in open_buses(
        backend, shapes, waves=str(Path(out_dir) / "waves") if waves else None)]
    agent = Agent(buses, cfg, decl)
    if ck is not None:
        load_agent_state(agent, ck)
    try:
        return run_with_agent(agent, scenario, backend=backend, seed=seed, steps=steps,
                              learn=learn, out_dir=out_dir, progress=progress,
                              bus_counter=lambda: sum(b.accesses for b in buses))
    finally:
        for b in buses:
            close = getattr(b.bus, "close", None)
            if close:
                close()


def check_board_options(backend, *, port=None, baud=None, waves=False, uart_divisor=None):
    """The options of a board (``port``, ``baud``: None for the default) and of the UART
    co-simulation (``uart_divisor``), each with its backend; MbaError otherwise."""
    if backend == "serial":
        if port is None:
            raise MbaError("backend serial needs --port DEV: the board's serial port")
        if waves:
            raise MbaError("a board writes no waves; allowed with --backend serial: no --waves")
        if baud is not None and (isinstance(baud, bool) or not isinstance(baud, int)
                                 or baud < 1):
            raise MbaError(f"--baud {baud} is out of range; allowed: an integer >= 1 (the "
                           f"board's bit rate, {DEFAULT_BAUD} unless it was built for another)")
    elif port is not None or baud is not None:
        raise MbaError(f"--port and --baud apply to --backend serial only, not {backend}")
    if uart_divisor is not None and backend not in COCOTB_BACKENDS:
        raise MbaError(f"--uart-divisor simulates the board top: it applies to --backend "
                       f"{' or '.join(COCOTB_BACKENDS)}, not {backend}")


def open_serial(port, baud):
    """The board's serial port, open at ``baud`` with :data:`REPLY_TIMEOUT_S`, its input
    emptied of anything an earlier session left there.

    ``port``: a device (``/dev/ttyUSB0``, ``COM3``) or a pyserial URL (``loop://``,
    ``socket://host:port``). MbaError when pyserial is missing or the port cannot be
    opened.
    """
    try:
        import serial
    except ImportError:
        raise MbaError("backend serial needs pyserial: pip install pyserial==3.5") from None
    try:
        stream = serial.serial_for_url(port, baudrate=baud, timeout=REPLY_TIMEOUT_S,
                                       write_timeout=REPLY_TIMEOUT_S)
        stream.reset_input_buffer()
    except (serial.SerialException, ValueError) as exc:
        raise MbaError(f"serial port {port}: cannot open it at {baud} baud: {exc}") from None
    return stream


def _run_on_board(port, baud, shapes, cfg, decl, ck, scenario, *, seed, steps, learn, out_dir,
                  progress):
    """``mba run --backend serial``: check what answers on ``port``, then the run (the
    line's errors, a failed port's too, come from SerialBus as MbaError)."""
    stream = open_serial(port, baud)
    try:
        line = SerialBus(stream)
        bus = CountingBus(line)
        try:
            # the checks only read; the probe on the model has vetted the rest
            agent = Agent(open_coprocessor(bus, shapes), cfg, decl)
            if ck is not None:
                load_agent_state(agent, ck)
            summary = run_with_agent(agent, scenario, backend="serial", seed=seed,
                                     steps=steps, learn=learn, out_dir=out_dir,
                                     progress=progress, bus_counter=lambda: bus.accesses,
                                     details=lambda: {"port": port, "baud": baud,
                                                      "link": line.stats.figures()})
            line.flush()             # the last writes reach the board before the port closes
            return summary
        except MbaError as exc:
            raise MbaError(f"serial port {port} at {baud} baud: {exc}") from None
    finally:
        stream.close()
