"""Speed of the closed loop over the board top's UART bridge (``docs/serial.md``).

    python bench/speed/serial.py [--steps 30] [--divisor 8] [--sim icarus]

One run of ``two_rooms`` (seed 3, learning on, no checkpoint) each way: the golden
model; the coprocessor's AXI4-Lite port under cocotb (``mba run --backend icarus``);
the board top's UART bridge under cocotb, the firmware in the simulator's process
(``--uart-divisor``); and ``mba run --backend serial`` against a simulated board on a
pseudo-terminal (:mod:`sim.cosim.board`). Prints the episode's steps/s, the simulated
cycles and bus accesses per step and the wall time with the build, and checks that
the four decoder trace digests agree.
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from sim.cli import main as mba
from sim.cosim.board import simulated_board
from sim.loop import agent_shapes
from sim.run import run


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--divisor", type=int, default=8, help="clock cycles a UART bit")
    ap.add_argument("--sim", default="icarus", choices=("icarus", "verilator"))
    args = ap.parse_args()
    common = dict(seed=3, steps=args.steps, progress=False)
    rows = []
    with tempfile.TemporaryDirectory(prefix="mba-bench-serial-") as tmp:
        tmp = Path(tmp)
        ways = [("model", lambda out: run("two_rooms", "model", out_dir=out, **common)),
                (f"{args.sim}, AXI4-Lite port",
                 lambda out: run("two_rooms", args.sim, out_dir=out, build_dir=tmp / "b",
                                 **common)),
                (f"{args.sim}, UART bridge, D={args.divisor}",
                 lambda out: run("two_rooms", args.sim, out_dir=out, build_dir=tmp / "b",
                                 uart_divisor=args.divisor, **common))]
        for k, (name, fn) in enumerate(ways):
            t = time.perf_counter()
            s = fn(tmp / str(k))
            rows.append((name, s, time.perf_counter() - t))
        t = time.perf_counter()
        with simulated_board(agent_shapes(), build_root=tmp / "board", sim=args.sim,
                             divisor=args.divisor) as port:
            out = tmp / "serial"
            if mba(["run", "--scenario", "two_rooms", "--backend", "serial", "--port", port,
                    "--seed", "3", "--steps", str(args.steps), "--out", str(out)]) != 0:
                return 1
        s = json.loads((out / "summary.json").read_text())
        rows.append((f"serial on a pty, {args.sim} board, D={args.divisor}", s,
                     time.perf_counter() - t))
    print(f"\n{'way':42s} {'steps/s':>8s} {'cycles/step':>12s} {'accesses/step':>14s} "
          f"{'wall with build':>16s}")
    for name, s, wall in rows:
        print(f"{name:42s} {s['steps_per_s']:8.1f} {s.get('cycles_per_step', '-'):>12} "
              f"{s.get('bus_accesses_per_step', '-'):>14} {wall:14.1f} s")
    digests = {s["decoder_trace_sha256"] for _, s, _ in rows}
    print("decoder trace digests:", "all equal" if len(digests) == 1 else "DIFFER",
          next(iter(digests))[:16] if len(digests) == 1 else digests)
    return 0 if len(digests) == 1 else 1


if __name__ == "__main__":
    sys.exit(main())
