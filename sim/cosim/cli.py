"""``mba decode`` and ``mba demo``: a decode stream on any backend from the command line."""

from pathlib import Path

from hdl.contract.errors import MbaError
from hdl.contract.fileio import (FORCE_HELP, VERILOG, WAVES, check_output_dir,
                                 check_overwrite)
from hdl.contract.options import (add_decoder_options, add_learning_options, learning_from_args,
                      params_from_args)

from .decode_job import run_decode
from .runner import add_sim_verilog_option
from .stream import (DECODE_CSV, INPUT_CSV, TABLE_JSON, parse_range, read_inputs,
                     table_json)

#: The files ``mba demo`` writes into ``--out``, and their kinds.
DEMO_OUTPUTS = {"inputs.csv": INPUT_CSV, "decode-model.csv": DECODE_CSV,
                "decode-amaranth.csv": DECODE_CSV, "state.json": TABLE_JSON,
                "arm_decoder.v": VERILOG}


def register(sub):
    p = sub.add_parser(
        "decode", help="run the ARM decoder over a CSV stream of raw inputs",
        description="Decode a stream of raw input vectors (CSV: one row of n comma-separated "
                    "integers per input, no header) and write one row per input: the active "
                    "neuron indices (space-separated), the created index (or -1), the pruned "
                    "index (or -1). The same input gives byte-identical output on every backend.")
    p.add_argument("--backend", default="model",
                   help="model | amaranth | icarus | verilator (default model)")
    p.add_argument("--input", required=True, metavar="IN.csv")
    p.add_argument("--out", required=True, metavar="OUT.csv")
    p.add_argument("--range", dest="range_", metavar="LOW:HIGH",
                   help="raw range of every dimension for the normaliser "
                        "(default: each dimension's smallest and largest value in the input)")
    p.add_argument("--state-out", metavar="STATE.json",
                   help="write the final neuron table (allocated neurons) as JSON")
    p.add_argument("--waves", metavar="FILE", help="write waves: a VCD (amaranth), an FST "
                   "(icarus) or a VCD (verilator)")
    p.add_argument("--build-dir", metavar="DIR",
                   help="icarus/verilator: build here (default: a temporary directory)")
    add_sim_verilog_option(p)
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    add_decoder_options(p)
    add_learning_options(p)
    p.set_defaults(func=_decode)

    p = sub.add_parser("demo", help="decoder demo: clusters through model and RTL",
                       description="Decode a seeded stream of four clusters of range readings on "
                                   "the golden model and on the RTL (Amaranth simulator), check "
                                   "both byte-identical, and write the Verilog.")
    p.add_argument("--out", default="runs/demo", metavar="DIR")
    p.add_argument("--rows", type=int, default=600)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.set_defaults(func=_demo)


def _decode(args):
    from .backends import BACKENDS
    from hdl.contract.fileio import atomic_write_text
    if args.backend not in BACKENDS:
        raise MbaError(f"unknown backend {args.backend!r}: choose one of {', '.join(BACKENDS)}")
    params = params_from_args(args)
    learning = learning_from_args(args)
    rows = read_inputs(args.input, params.dims)
    if args.range_:
        ranges = [parse_range(args.range_)] * params.dims
    else:
        ranges = []
        for i in range(params.dims):
            lo = min(r[i] for r in rows)
            hi = max(r[i] for r in rows)
            ranges.append((lo, hi if hi > lo else lo + 1))
    # every output checked before anything is written (docs/inputs.md)
    if not args.force and _same_file(args.input, args.out):
        raise MbaError(f"--out {args.out} is the --input file; allowed: another file name, "
                       "or --force to replace the input by its decode")
    check_overwrite(args.out, DECODE_CSV, force=args.force, option="--out")
    if args.state_out:
        check_overwrite(args.state_out, TABLE_JSON, force=args.force, option="--state-out")
    if args.waves:
        check_overwrite(args.waves, WAVES, force=args.force, option="--waves")
    text, table, regs = run_decode(args.backend, params, learning, rows, ranges,
                                   waves=args.waves, build_dir=args.build_dir,
                                   rewrite=args.sim_verilog)
    atomic_write_text(args.out, text)
    used = sum(n.valid for n in table)
    if args.state_out:
        atomic_write_text(args.state_out, table_json(params, learning, table, regs))
    print(f"{args.backend}: {len(rows)} inputs decoded, {used} neurons in use; wrote {args.out}")
    return 0


def _same_file(a, b):
    try:
        return Path(a).samefile(b)
    except (OSError, ValueError):
        return False


def _demo(args):
    import hashlib
    import time

    import numpy as np

    from hdl.contract.fileio import atomic_write_text
    from hdl.contract.params import DecoderParams, LearningParams
    out = Path(args.out)
    if args.rows < 1:
        raise MbaError(f"--rows {args.rows} is out of range; allowed: >= 1")
    if not 0 <= args.seed < 2 ** 63:
        raise MbaError(f"--seed {args.seed} is out of range; allowed: 0 <= S < 2**63")
    check_output_dir(out, DEMO_OUTPUTS, force=args.force, option="--out")
    params = DecoderParams(neurons=32, dims=2, lanes=2)
    learning = LearningParams()
    rng = np.random.default_rng(args.seed)
    # Four situations of (shortest, longest) front range reading, in cm.
    centres = np.array([[80, 200], [150, 600], [400, 450], [90, 640]])
    rows = np.clip(centres[rng.integers(0, 4, args.rows)] + rng.normal(0, 15, (args.rows, 2)),
                   0, 660).astype(int).tolist()
    atomic_write_text(out / "inputs.csv", "".join(f"{a},{b}\n" for a, b in rows))
    digests = {}
    for backend in ("model", "amaranth"):
        t = time.perf_counter()
        text, table, regs = run_decode(backend, params, learning, rows, [(0, 660)] * 2)
        dt = time.perf_counter() - t
        atomic_write_text(out / f"decode-{backend}.csv", text)
        digests[backend] = hashlib.sha256(text.encode()).hexdigest()
        used = sum(n.valid for n in table)
        print(f"{backend:9s} {len(rows)} decodes in {dt:6.2f} s, {used} neurons, "
              f"sha256 {digests[backend][:16]}")
    atomic_write_text(out / "state.json", table_json(params, learning, table, regs))
    from hdl.flow.verilog import write_verilog
    write_verilog(out / "arm_decoder.v", params, learning)
    same = len(set(digests.values())) == 1
    print(f"model and RTL outputs {'byte-identical' if same else 'DIFFER'}; "
          f"wrote {out}/inputs.csv, decode-*.csv, state.json, arm_decoder.v")
    return 0 if same else 1
