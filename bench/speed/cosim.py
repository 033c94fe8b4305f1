"""Closed-loop speed per backend: steps per second of the whole agent (five decoders)
in the two-room workspace, with cycles per step and the simulator's raw cycle rate of
the same coprocessor design beside them (the limit), each the median of three runs
(amaranth: one). The last column is that limit as steps per second: the raw
decoding rate over the cycles a step takes, what the simulator alone allows with no
firmware, world or bus model at all. The simulators run each Verilog rewrite
(``hdl.flow.verilog.REWRITES``: ``exact``, ``proven``, and on Icarus ``gated``), so that the
gain of each is measured. Prints its figures; docs/results.md records them.

    python bench/speed/cosim.py [--steps 300]
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from hdl.flow.verilog import write_coprocessor_verilog
from sim.cosim import runner
from sim.loop import agent_shapes
from sim.loop import agent_config
from sim.run import run
from sim.train import train

HERE = Path(__file__).resolve().parent


def raw_rate(sim, shapes, root, rewrite):
    built = runner.build(shapes[0], sim, build_root=root, toplevel="mba_coprocessor",
                         name=f"rate-{rewrite}", hdl_clock=True, rewrite=rewrite,
                         verilog_fn=lambda p: write_coprocessor_verilog(
                             p, shapes, name="mba_coprocessor"))
    out = Path(root) / f"rate-{sim}.json"
    runner.run(built, "tb_cycle_rate", test_dir=HERE,
               extra_env={"MBA_RATE_OUT": str(out), "MBA_DECODERS": str(len(shapes)),
                          "COCOTB_LOG_LEVEL": "WARNING"})
    return json.loads(out.read_text())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300, help="steps per hardware run")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="mba-bench-") as tmp:
        ckpt = Path(tmp) / "two_rooms.npz"
        t = time.perf_counter()
        train("two_rooms", 30, seed=1, out=ckpt)
        print(f"training: 30 episodes of two_rooms on the model in {time.perf_counter() - t:.1f} s")
        shapes = agent_shapes(agent_config(ckpt))
        plan = [("model", None, None), ("amaranth", 30, None),
                ("icarus", args.steps, "exact"), ("icarus", args.steps, "proven"),
                ("icarus", args.steps, "gated"), ("verilator", args.steps, "exact"),
                ("verilator", args.steps, "proven")]
        print(f"{'backend':19s} {'steps':>6s} {'steps/s':>9s} {'cycles/step':>12s} "
              f"{'bus/step':>9s} {'raw idle cyc/s':>15s} {'raw decoding cyc/s':>19s} "
              f"{'sim-only steps/s':>17s}")
        for backend, steps, rewrite in plan:
            # The median of three runs (the machine's speed varies from run to run).
            extra = {"rewrite": rewrite} if rewrite else {}
            runs = [run("two_rooms", backend, seed=1, checkpoint=ckpt, steps=steps,
                        out_dir=Path(tmp) / backend, progress=False, build_dir=Path(tmp) / "b",
                        **extra)
                    for _ in range(1 if backend == "amaranth" else 3)]
            s = sorted(runs, key=lambda r: r["steps_per_s"])[len(runs) // 2]
            rate = raw_rate(backend, shapes, Path(tmp) / "r", rewrite) if rewrite else {}
            label = f"{backend} ({rewrite})" if rewrite else backend
            limit = rate["decoding_cycles_per_s"] / s["cycles_per_step"] if rate \
                else float("nan")
            print(f"{label:19s} {s['steps']:>6d} {s['steps_per_s']:>9.1f} "
                  f"{s.get('cycles_per_step', float('nan')):>12.1f} "
                  f"{s['bus_accesses_per_step']:>9.1f} "
                  f"{rate.get('idle_cycles_per_s', float('nan')):>15,.0f} "
                  f"{rate.get('decoding_cycles_per_s', float('nan')):>19,.0f} "
                  f"{limit:>17,.0f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
