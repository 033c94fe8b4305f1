"""nextpnr's placement alone, for several placer timing weights and seeds: the Fmax
nextpnr estimates after placing the default coprocessor (5 decoders, N = 128, n = 2,
W = 8, L = 1) on the ULX3S's ECP5-85F, before routing. The flow's weight
(``hdl.flow.pnr.PLACER_OPTS``) was chosen from these figures; the routed Fmax of each
choice is ``mba synth --platform ulx3s --top coprocessor --seed S`` (docs/fpga.md,
section 9). yosys runs once (~20 s); each placement about a minute on one core.

    .venv/bin/python bench/fpga/placer.py [--weights 10 20 40 100] [--seeds 1 2]
        [--json OUT]
"""

import argparse
import json
import re
import sys
import tempfile
import time
from pathlib import Path

from hdl.contract.params import DecoderParams
from hdl.rtl.coprocessor import DEFAULT_DECODERS
from hdl.flow.pnr import ECP5_GOAL_MHZ, nextpnr_command, synth_ecp5, tool_versions
from hdl.flow.tools import run_tool
from hdl.flow.verilog import coprocessor_verilog

#: nextpnr's log line of a clock's Fmax (after placement: its estimate)
FMAX_LINE = re.compile(r"Max frequency for clock '[^']*': ([0-9.]+) MHz")


def placement_estimate(wd, weight, seed):
    """Place ``wd/netlist.json`` with the HeAP placer's timing weight ``weight``;
    nextpnr's Fmax estimate after placement, in MHz, and the seconds it took."""
    t = time.time()
    cmd = nextpnr_command(ECP5_GOAL_MHZ, seed,
                          placer_opts=("--placer-heap-timingweight", str(weight)))
    (Path(wd) / "pnr.log").unlink(missing_ok=True)
    run_tool(cmd + ["--no-route"], wd, "nextpnr-ecp5", tail=2)
    found = FMAX_LINE.findall((Path(wd) / "pnr.log").read_text())
    if not found:
        raise SystemExit(f"no Fmax estimate in nextpnr's log (weight {weight}, seed {seed})")
    return float(found[-1]), round(time.time() - t, 1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", type=int, nargs="+", default=[10, 20, 40, 100],
                    help="HeAP placer timing weights (nextpnr's default: 10)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--json", metavar="OUT", help="write the figures here")
    args = ap.parse_args(argv)
    print("tools:", tool_versions())
    text = coprocessor_verilog([DecoderParams()] * DEFAULT_DECODERS, name="mba_coprocessor")
    rows = []
    with tempfile.TemporaryDirectory(prefix="mba-placer-") as wd:
        synth_ecp5(text, "mba_coprocessor", wd)
        for weight in args.weights:
            for seed in args.seeds:
                mhz, secs = placement_estimate(wd, weight, seed)
                rows.append({"timing_weight": weight, "seed": seed,
                             "estimated_fmax_mhz": mhz, "wall_s": secs})
                print(f"timing weight {weight:>4}, seed {seed}: estimated Fmax after "
                      f"placement {mhz:.2f} MHz [{secs} s]", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
