"""``mba decode``, ``mba regmap`` and ``mba demo``: the decoder from the command line."""

import csv
import io
import json
import sys
from pathlib import Path

from ..errors import MbaError
from .options import (add_decoder_options, add_learning_options, learning_from_args,
                      params_from_args)

TABLE_FORMAT = "mba-arm-table"
TABLE_VERSION = 1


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
    add_decoder_options(p)
    add_learning_options(p)
    p.set_defaults(func=_decode)

    p = sub.add_parser("regmap", help="print the decoder's register map",
                       description="Print the register map of a decoder shape as a Markdown table.")
    add_decoder_options(p)
    p.set_defaults(func=_regmap)

    p = sub.add_parser("demo", help="decoder demo: clusters through model and RTL",
                       description="Decode a seeded stream of four clusters of range readings on "
                                   "the golden model and on the RTL (Amaranth simulator), check "
                                   "both byte-identical, and write the Verilog.")
    p.add_argument("--out", default="runs/demo", metavar="DIR")
    p.add_argument("--rows", type=int, default=600)
    p.add_argument("--seed", type=int, default=1)
    p.set_defaults(func=_demo)


def read_inputs(path, dims):
    """Rows of ``dims`` integers from a CSV file; errors name the file and line."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise MbaError(f"cannot read {path}: {exc.strerror}") from None
    rows = []
    for lineno, row in enumerate(csv.reader(io.StringIO(text)), 1):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != dims:
            raise MbaError(f"{path}:{lineno}: expected {dims} comma-separated integers, "
                           f"found {len(row)} fields")
        try:
            vals = [int(c) for c in row]
        except ValueError:
            raise MbaError(f"{path}:{lineno}: not an integer in {row!r}") from None
        for v in vals:
            if not -32768 <= v <= 32767:
                raise MbaError(f"{path}:{lineno}: {v} is outside the raw input range "
                               f"-32768..32767")
        rows.append(vals)
    if not rows:
        raise MbaError(f"{path}: no input rows")
    return rows


def parse_range(text):
    try:
        low, high = (int(x) for x in text.split(":"))
    except ValueError:
        raise MbaError(f"--range must be LOW:HIGH with integers LOW < HIGH, not {text!r}") from None
    if high <= low:
        raise MbaError(f"--range must be LOW:HIGH with integers LOW < HIGH, not {text!r}")
    return low, high


def format_result(r):
    """One output row: active indices, created, pruned."""
    created = -1 if r.created is None else r.created
    pruned = -1 if r.pruned is None else r.pruned
    return f"{' '.join(map(str, r.active))},{created},{pruned}\n"


def decode_rows(bus, params, learning, rows, ranges):
    """Decode ``rows`` through the driver on ``bus``: (output text, table, registers).

    ``ranges`` is the raw (low, high) range of each dimension.
    """
    from ..firmware.driver import ArmDecoderDriver
    drv = ArmDecoderDriver(bus, params)
    drv.configure(learning, ranges=[tuple(r) for r in ranges])
    out = [format_result(drv.decode(x)) for x in rows]
    return "".join(out), drv.read_table(), drv.registers()


def run_decode(backend, params, learning, rows, ranges, *, waves=None, build_dir=None):
    """Decode ``rows`` on a fresh decoder of ``backend``: (output text, table, registers)."""
    if backend in ("icarus", "verilator"):
        from ..rtlsim.decode_job import run_job
        return run_job(backend, params, learning, rows, ranges, waves=waves,
                       build_dir=build_dir)
    from ..backends import open_bus
    bus = open_bus(backend, params, learning=learning, waves=waves)
    try:
        return decode_rows(bus, params, learning, rows, ranges)
    finally:
        close = getattr(bus, "close", None)
        if close:
            close()


def table_json(params, learning, table, registers):
    neurons = [{"index": j, "c": list(n.c), "t": n.t, "pr": n.pr}
               for j, n in enumerate(table) if n.valid]
    return json.dumps({"format": TABLE_FORMAT, "version": TABLE_VERSION,
                       "params": params.to_dict(), "learning": learning.to_dict(),
                       "registers": registers, "neurons": neurons}, indent=1) + "\n"


def _decode(args):
    from ..backends import BACKENDS
    from ..fileio import atomic_write_text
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
    text, table, regs = run_decode(args.backend, params, learning, rows, ranges,
                                   waves=args.waves, build_dir=args.build_dir)
    atomic_write_text(args.out, text)
    used = sum(n.valid for n in table)
    if args.state_out:
        atomic_write_text(args.state_out, table_json(params, learning, table, regs))
    print(f"{args.backend}: {len(rows)} inputs decoded, {used} neurons in use; wrote {args.out}")
    return 0


def _regmap(args):
    from .regmap import register_map
    sys.stdout.write(register_map(params_from_args(args)).markdown())
    return 0


def _demo(args):
    import hashlib
    import time

    import numpy as np

    from ..fileio import atomic_write_text
    from .params import DecoderParams, LearningParams
    out = Path(args.out)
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
    from ..hdl.verilog import write_verilog
    write_verilog(out / "arm_decoder.v", params, learning)
    same = len(set(digests.values())) == 1
    print(f"model and RTL outputs {'byte-identical' if same else 'DIFFER'}; "
          f"wrote {out}/inputs.csv, decode-*.csv, state.json, arm_decoder.v")
    return 0 if same else 1
