"""The default ULX3S bitstream (``mba build --platform ulx3s``: five decoders of N = 128
behind the UART bridge, the PLL clock and the board reset) over nextpnr seeds: for each,
whether it meets the design clock, Fmax, the margin, the critical path and where it
lies, and the resources. Each run is ``hdl.flow.build.build_bitstream`` with the seed
changed and ``--timing-allow-fail`` (so a seed that misses still reports its path);
``mba build`` itself uses seed 1 and fails when timing is not met.

    .venv/bin/python bench/fpga/board_ecp5.py [--seeds 1 2 3 4 5] [--clock-mhz 100]
        [--decoders 5] [--neurons 128] [--json OUT]

Figures: docs/fpga.md, section 7 ("The default bitstream").
"""

import argparse
import json
import tempfile
import time

from hdl.contract.bridge import ECP5_CLOCK_HZ
from hdl.contract.params import DecoderParams
from hdl.flow.build import build_bitstream
from hdl.flow.pnr import decode_figures, tool_versions


def one(seed, clock_hz, decoders):
    t = time.time()
    with tempfile.TemporaryDirectory(prefix="mba-board-bench-") as tmp:
        rep = build_bitstream("ulx3s", tmp, decoders=decoders, clock_hz=clock_hz,
                              seed=seed, allow_timing_fail=True)
    rep["wall_s"] = round(time.time() - t, 1)
    rep["meets"] = rep["fmax_mhz"] >= rep["constraint_mhz"]
    rep["margin"] = round(rep["fmax_mhz"] / rep["constraint_mhz"] - 1, 4)
    rep["decode"] = decode_figures(decoders[0], rep["constraint_mhz"])
    return rep


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--clock-mhz", type=float, default=ECP5_CLOCK_HZ / 1e6)
    ap.add_argument("--decoders", type=int, default=5)
    ap.add_argument("--neurons", type=int, default=DecoderParams().neurons)
    ap.add_argument("--json", metavar="OUT", help="write every report here")
    args = ap.parse_args(argv)
    decoders = [DecoderParams(neurons=args.neurons)] * args.decoders
    print("tools:", tool_versions())
    print("| seed | meets | Fmax (MHz) | margin | critical path (ns, levels) | from -> to "
          "| LUT4 | FF | DP16KD | wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    runs = []
    for seed in args.seeds:
        r = one(seed, round(args.clock_mhz * 1e6), decoders)
        runs.append(r)
        cp = r["critical_path"]
        print(f"| {seed} | {'yes' if r['meets'] else 'no'} | {r['fmax_mhz']:.2f} | "
              f"{100 * r['margin']:+.1f}% | {cp['delay_ns']:.2f}, {r['logic_levels']} | "
              f"{cp['from']} -> {cp['to']} | {r['luts']} | {r['ffs']} | {r['ramb16']} | "
              f"{r['wall_s']:.0f} |", flush=True)
    met = sum(r["meets"] for r in runs)
    d = runs[0]["decode"]
    print(f"met on {met} of {len(runs)} seeds at {args.clock_mhz:g} MHz; a full-table decode "
          f"(N = {args.neurons}): {d['cycles']} cycles, {d['ns']} ns at the design clock")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"clock_mhz": args.clock_mhz, "runs": runs}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
