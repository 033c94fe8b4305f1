"""The decode stream of ``mba decode``: its input CSV, its output rows, the table JSON.

The formats are the same on every backend, so that the same input gives byte-identical
output on each (``docs/arm-decoder.md``, "mba decode").
"""

import csv
import io
import json
from pathlib import Path

from firmware.driver import ArmDecoderDriver
from hdl.contract.errors import MbaError

__all__ = ["TABLE_FORMAT", "TABLE_VERSION", "read_inputs", "parse_range", "format_result",
           "decode_rows", "table_json"]

TABLE_FORMAT = "mba-arm-table"
TABLE_VERSION = 1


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
    drv = ArmDecoderDriver(bus, params)
    drv.configure(learning, ranges=[tuple(r) for r in ranges])
    out = [format_result(drv.decode(x)) for x in rows]
    return "".join(out), drv.read_table(), drv.registers()


def table_json(params, learning, table, registers):
    neurons = [{"index": j, "c": list(n.c), "t": n.t, "pr": n.pr}
               for j, n in enumerate(table) if n.valid]
    return json.dumps({"format": TABLE_FORMAT, "version": TABLE_VERSION,
                       "params": params.to_dict(), "learning": learning.to_dict(),
                       "registers": registers, "neurons": neurons}, indent=1) + "\n"
