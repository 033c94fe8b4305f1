"""Speed of the serial link and of the closed loop over it (``docs/serial.md``).

    python bench/speed/serial.py [--sim verilator] [--steps 30] [--single 100]
                                 [--no-wall]

**The line** (simulated time): the board top's RTL with the divisor a board has at a
bit rate, 217 (115,207 baud from the ULX3S's 25 MHz) and 8 (3,000,000 baud from a 24 MHz
clock), the host's SerialBus over cocotbext-uart's models on its pins
(``bench/speed/tb_serial_line.py``), three workloads: decoder 0's table written and read
back (batched), reads one at a time (one frame each), and ``--steps`` steps of the
closed loop. Each is timed in the board's clock cycles, turned into seconds at the
board's clock, and compared with the line's byte-rate limit for the same traffic: the
bytes it put on the wire in both directions, at baud / 10 bytes a second (half
duplex: a frame, then its reply). The host's own time between frames is not in it
(the simulation stands still meanwhile), nor a USB adapter's latency. The wall time of
each workload and the simulator's cycles per second say how fast the simulation
itself ran.

**The closed loop** (wall time, unless ``--no-wall``): one run of ``two_rooms``
(seed 3, learning on) each way: the golden model; the coprocessor's AXI4-Lite port
under cocotb; the board top's UART bridge under cocotb (``--uart-divisor 8``); and
``mba run --backend serial`` against a simulated board on a pseudo-terminal. Prints
steps/s, cycles and accesses per step, and checks that the trace digests agree.
"""

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from firmware.declaration import paper_declaration
from sim.cli import main as mba
from sim.cosim import runner
from sim.cosim.board import simulated_board
from sim.cosim.closed_loop import build_top
from sim.loop import agent_config, agent_shapes
from sim.run import run

HERE = Path(__file__).resolve().parent
#: (label, divisor, the board's clock in Hz): the bit rate is clock / divisor.
LINES = (("115,200 baud: ULX3S, 25 MHz, D = 217", 217, 25e6),
         ("3,000,000 baud: 24 MHz, D = 8", 8, 24e6))


def line_rows(sim, divisor, hz, *, steps, single, tmp):
    """The workloads of ``tb_serial_line`` on a board of ``divisor``, with figures."""
    shapes = agent_shapes(agent_config(None, None), paper_declaration())
    built = build_top(sim, shapes, build_root=tmp / "build", uart_divisor=divisor)
    out = tmp / f"line-{divisor}.json"
    job = tmp / f"line-{divisor}-job.json"
    job.write_text(json.dumps({"out": str(out), "divisor": divisor, "steps": steps,
                               "single": single}))
    t = time.perf_counter()
    runner.run(built, "tb_serial_line", test_dir=HERE,
               extra_env={"MBA_SERIAL_LINE_JOB": str(job), **runner.JOB_LOG_ENV})
    wall = time.perf_counter() - t
    baud = hz / divisor
    rows = json.loads(out.read_text())
    for r in rows:
        board_s = r["cycles"] / hz
        per_access = r["line_bytes"] / r["accesses"]
        r.update(board_s=board_s, per_access=per_access, baud=baud,
                 accesses_per_s=r["accesses"] / board_s,
                 limit_per_s=baud / 10 / per_access,
                 wall_cycles_per_s=r["cycles"] / r["wall_s"])
        r["fraction"] = r["accesses_per_s"] / r["limit_per_s"]
        if r["steps"]:
            r["steps_per_s"] = r["steps"] / board_s
    return rows, wall


def print_line(label, rows, wall):
    print(f"\n{label} ({wall:.0f} s with the build)")
    print(f"{'workload':9s} {'accesses':>8s} {'bytes/acc':>9s} {'acc/s':>9s} "
          f"{'limit/s':>9s} {'of limit':>8s} {'steps/s':>8s} {'wall acc/s':>10s} "
          f"{'sim cyc/s':>10s}")
    for r in rows:
        steps = f"{r['steps_per_s']:8.1f}" if r.get("steps_per_s") else f"{'-':>8s}"
        print(f"{r['workload']:9s} {r['accesses']:8d} {r['per_access']:9.2f} "
              f"{r['accesses_per_s']:9.0f} {r['limit_per_s']:9.0f} {r['fraction']:8.3f} "
              f"{steps} {r['accesses'] / r['wall_s']:10.1f} "
              f"{r['wall_cycles_per_s']:10.0f}")


def wall_rows(sim, steps, tmp):
    """The closed loop each way, in wall time (the module docstring)."""
    common = dict(seed=3, steps=steps, progress=False)
    rows = []
    ways = [("model", lambda out: run("two_rooms", "model", out_dir=out, **common)),
            (f"{sim}, AXI4-Lite port",
             lambda out: run("two_rooms", sim, out_dir=out, build_dir=tmp / "b", **common)),
            (f"{sim}, UART bridge, D=8",
             lambda out: run("two_rooms", sim, out_dir=out, build_dir=tmp / "b",
                             uart_divisor=8, **common))]
    for k, (name, fn) in enumerate(ways):
        t = time.perf_counter()
        s = fn(tmp / str(k))
        rows.append((name, s, time.perf_counter() - t))
    t = time.perf_counter()
    with simulated_board(agent_shapes(), build_root=tmp / "board", sim=sim,
                         divisor=8) as port:
        out = tmp / "serial"
        if mba(["run", "--scenario", "two_rooms", "--backend", "serial", "--port", port,
                "--seed", "3", "--steps", str(steps), "--out", str(out)]) != 0:
            raise SystemExit(1)
    s = json.loads((out / "summary.json").read_text())
    rows.append((f"serial on a pty, {sim} board, D=8", s, time.perf_counter() - t))
    return rows


def print_wall(rows):
    print(f"\n{'way':42s} {'steps/s':>8s} {'cycles/step':>12s} {'accesses/step':>14s} "
          f"{'wall with build':>16s}")
    for name, s, wall in rows:
        print(f"{name:42s} {s['steps_per_s']:8.1f} {s.get('cycles_per_step', '-'):>12} "
              f"{s.get('bus_accesses_per_step', '-'):>14} {wall:14.1f} s")
    digests = {s["decoder_trace_sha256"] for _, s, _ in rows}
    print("decoder trace digests:", "all equal" if len(digests) == 1 else "DIFFER",
          next(iter(digests))[:16] if len(digests) == 1 else digests)
    return len(digests) == 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--single", type=int, default=100, help="reads one at a time")
    ap.add_argument("--sim", default="verilator", choices=runner.SIMULATORS)
    ap.add_argument("--no-wall", action="store_true", help="the line figures only")
    args = ap.parse_args()
    ok = True
    with tempfile.TemporaryDirectory(prefix="mba-bench-serial-") as tmp:
        tmp = Path(tmp)
        for label, divisor, hz in LINES:
            rows, wall = line_rows(args.sim, divisor, hz, steps=args.steps,
                                   single=args.single, tmp=tmp)
            print_line(label, rows, wall)
        if not args.no_wall:
            ok = print_wall(wall_rows(args.sim, args.steps, tmp))
    print(f"(cores: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} at the end)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
