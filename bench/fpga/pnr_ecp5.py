"""Place and route on the ULX3S's ECP5-85F (speed 6): Fmax, critical path, resources
and decode time of the default coprocessor (5 decoders, N = 128, n = 2, W = 8) for
L = 1, 2, 4, 8 lanes, and of L = 1 over several seeds (how much Fmax moves with the
placement alone). Each run is ``hdl.flow.pnr.place_and_route`` on the exact text of
``mba verilog --top coprocessor --lanes L`` (a few minutes each on one core).

    .venv/bin/python bench/fpga/pnr_ecp5.py [--lanes 1 2 4 8] [--seeds 1 2 3]
        [--time-limit MIN] [--json OUT]

A run whose nextpnr has not finished after ``--time-limit`` minutes (default 40) is
stopped and recorded as not routed (``"routed": false``), and the bench goes on.

Figures: docs/fpga.md, section 9.
"""

import argparse
import json
import sys
import time
from pathlib import Path

from hdl.contract.errors import MbaError
from hdl.contract.params import DecoderParams
from hdl.rtl.coprocessor import DEFAULT_DECODERS
from hdl.flow.pnr import ECP5_GOAL_MHZ, decode_figures, place_and_route, tool_versions
from hdl.flow.verilog import coprocessor_verilog


def one(lanes, seed, time_limit):
    p = DecoderParams(lanes=lanes)
    text = coprocessor_verilog([p] * DEFAULT_DECODERS, name="mba_coprocessor")
    t = time.time()
    try:
        rep = place_and_route(text, "mba_coprocessor", freq_mhz=ECP5_GOAL_MHZ, seed=seed,
                              timeout_min=time_limit)
    except MbaError as e:
        return {"lanes": lanes, "seed": seed, "routed": False, "error": str(e),
                "wall_s": round(time.time() - t, 1)}
    rep["wall_s"] = round(time.time() - t, 1)
    rep["lanes"] = lanes
    rep["routed"] = True
    rep["decode"] = decode_figures(p, rep["fmax_mhz"])
    return rep


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lanes", type=int, nargs="+", default=[1, 2, 4, 8])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3],
                    help="seeds for L = 1 (the other L: seed 1)")
    ap.add_argument("--time-limit", type=float, default=40.0, metavar="MIN",
                    help="stop a run's nextpnr after MIN minutes (default 40)")
    ap.add_argument("--json", metavar="OUT", help="write every report here")
    args = ap.parse_args(argv)
    print("tools:", tool_versions())
    runs = []
    for lanes in args.lanes:
        for seed in (args.seeds if lanes == 1 else [1]):
            rep = one(lanes, seed, args.time_limit)
            runs.append(rep)
            if not rep["routed"]:
                print(f"L={lanes} seed={seed}: not routed: {rep['error']} "
                      f"[{rep['wall_s']} s]", flush=True)
            else:
                _print(rep)
            if args.json:                # after each run: a long one may be stopped
                Path(args.json).write_text(json.dumps(runs, indent=1) + "\n")
    return 0


def _print(rep):
    d, cp = rep["decode"], rep["critical_path"]
    print(f"L={rep['lanes']} seed={rep['seed']}: {rep['luts']} LUT4 "
          f"({100 * rep['use']['luts']:.1f}%), {rep['ffs']} FF, {rep['ramb16']} DP16KD, "
          f"{rep['mult18x18']} MULT18X18D, Fmax {rep['fmax_mhz']:.2f} MHz; decode "
          f"{d['cycles']} cycles = {d['ns']} ns ({d['per_second']:,}/s); path "
          f"{cp['delay_ns']} ns, {rep['logic_levels']} levels, {cp['from']} -> {cp['to']} "
          f"[{rep['wall_s']} s]", flush=True)


if __name__ == "__main__":
    sys.exit(main())
