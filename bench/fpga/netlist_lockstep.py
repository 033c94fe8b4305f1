"""A gate-level netlist in lockstep with the golden model (not in CI): the netlist
``synth_ecp5`` (``--family ecp5``, the ULX3S build) or ``synth_xilinx -family xc2v``
(``--family xc2v``, the xc2v2000 estimate) makes of the Verilog ``mba verilog``
writes, with yosys's cell models and ours of the cells it leaves as black boxes
(``hdl.flow.netlist``; a collided block-RAM read is X under Icarus, the old word
inverted under Verilator), driven by the soak's seeded random streams
(``cocotb_tests/tb_soak.py``; on the coprocessor each stream on one of its five
decoders, drawn at random). Prints decodes, decodes per second, mismatches.

    .venv/bin/python bench/fpga/netlist_lockstep.py [--family ecp5] [--top coprocessor]
        [--sim verilator] [--decodes 100000] [--seed 1]

Figures: docs/verification.md ("The gate-level netlist").
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from hdl.contract.params import DecoderParams
from hdl.flow.netlist import FAMILIES
from hdl.flow.verilog import coprocessor_verilog, decoder_verilog
from sim.cosim import runner

ROOT = Path(__file__).resolve().parents[2]
# tb_soak imports tests.support: the simulator inherits this path through PYTHONPATH
sys.path.insert(0, str(ROOT))
DECODERS = 5


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", choices=["decoder", "coprocessor"], default="coprocessor",
                    help="the default decoder, or the default coprocessor (five decoders)")
    ap.add_argument("--family", choices=list(FAMILIES), default="ecp5")
    ap.add_argument("--sim", choices=list(runner.SIMULATORS), default="verilator")
    ap.add_argument("--decodes", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    params = DecoderParams()
    if args.top == "decoder":
        text, top, decoders = decoder_verilog(params), runner.TOPLEVEL, 1
    else:
        text, top, decoders = coprocessor_verilog(), "mba_coprocessor", DECODERS
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mba-netlist-") as wd:
        wd = Path(wd)
        built, _ = runner.build_netlist(params, args.sim, text, top, wd, family=args.family)
        built_s = time.perf_counter() - t0
        out = wd / "soak.json"
        try:
            runner.run(built, "tb_soak", test_dir=ROOT / "cocotb_tests",
                       extra_env={"MBA_SOAK_DECODES": str(args.decodes),
                                  "MBA_SOAK_SEED": str(args.seed),
                                  "MBA_SOAK_DECODERS": str(decoders),
                                  "MBA_SOAK_OUT": str(out), "COCOTB_LOG_LEVEL": "WARNING"})
        except SystemExit:
            pass
        r = json.loads(out.read_text()) if out.exists() else None
    if r is None:
        print("the simulation did not finish")
        return 1
    print(f"{args.family} netlist of the {args.top} ({decoders} x {runner.shape_id(params)}) under "
          f"{args.sim}: {r['decodes']:,d} decodes (per decoder: "
          f"{', '.join(f'{n:,d}' for n in r['per_decoder'])}), "
          f"{r['decodes_per_s']:.1f} decodes/s, {r['mismatches']} mismatches; "
          f"synthesis and build {built_s:.0f} s; events: "
          + " ".join(f"{k}={v}" for k, v in r["events"].items()))
    if r.get("first_mismatch"):
        print("first mismatch:", r["first_mismatch"])
    return 1 if r["mismatches"] or r["decodes"] < args.decodes else 0


if __name__ == "__main__":
    sys.exit(main())
