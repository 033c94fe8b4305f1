"""The decode stream of ``mba decode``: its input CSV, its output rows, the table JSON.

The formats are the same on every backend, so that the same input gives byte-identical
output on each (``docs/arm-decoder.md``, "mba decode").
"""

import csv
import io
import json
import re
from pathlib import Path

from firmware.driver import ArmDecoderDriver
from hdl.contract.errors import MbaError
from hdl.contract.fileio import json_kind, lines_kind

__all__ = ["TABLE_FORMAT", "TABLE_VERSION", "read_inputs", "parse_range", "format_result",
           "decode_rows", "table_json", "DECODE_CSV", "INPUT_CSV", "TABLE_JSON"]

TABLE_FORMAT = "mba-arm-table"
TABLE_VERSION = 1


#: One field of the input CSV: an optional sign and decimal digits, spaces around allowed.
_INT = re.compile(r"[ \t]*([+-]?)([0-9]+)[ \t]*")
_RAW_LOW, _RAW_HIGH = -32768, 32767


def _field(text):
    """A field for a message: quoted, one line, short."""
    return repr(text if len(text) <= 40 else text[:37] + "...")


def read_inputs(path, dims):
    """Rows of ``dims`` integers from a CSV file; errors name the file and line.

    Allowed: UTF-8 text (a byte order mark is skipped), any line ends (LF, CRLF, CR),
    one row of ``dims`` comma-separated decimal integers -32768..32767 per line, blank
    lines skipped, at least one row.
    """
    try:
        raw = Path(path).read_bytes()
    except (OSError, ValueError) as exc:
        raise MbaError(f"cannot read {path}: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise MbaError(f"{path}:{line}: not UTF-8 text; allowed: a CSV file of integers, "
                       f"{dims} per row") from None
    rows = []
    reader = csv.reader(io.StringIO(text, newline=""))
    while True:
        try:
            row = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:
            raise MbaError(f"{path}:{reader.line_num}: not CSV ({exc}); allowed: {dims} "
                           "comma-separated integers per row") from None
        lineno = reader.line_num
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != dims:
            raise MbaError(f"{path}:{lineno}: expected {dims} comma-separated integers, "
                           f"found {len(row)} fields")
        vals = []
        for c in row:
            m = _INT.fullmatch(c)
            if m is None:
                raise MbaError(f"{path}:{lineno}: not an integer: {_field(c)}; allowed: "
                               f"{dims} decimal integers {_RAW_LOW}..{_RAW_HIGH} per row")
            sign, digits = m.groups()
            v = int(sign + digits) if len(digits.lstrip("0")) <= 6 else None
            if v is None or not _RAW_LOW <= v <= _RAW_HIGH:
                shown = v if v is not None else _field(c.strip())
                raise MbaError(f"{path}:{lineno}: {shown} is outside the raw input range "
                               f"{_RAW_LOW}..{_RAW_HIGH}")
            vals.append(v)
        rows.append(vals)
    if not rows:
        raise MbaError(f"{path}: no input rows; allowed: {dims} comma-separated integers per "
                       "row, at least one row")
    return rows


def _decode_line(line):
    """Whether ``line`` is one output row of :func:`format_result`."""
    return _OUT_ROW.fullmatch(line) is not None


def _input_line(line):
    return _IN_ROW.fullmatch(line) is not None


_OUT_ROW = re.compile(r"(?:[0-9]+(?: [0-9]+)*)?,(?:-1|[0-9]+),(?:-1|[0-9]+)")
_IN_ROW = re.compile(r"[ \t]*[+-]?[0-9]+[ \t]*(?:,[ \t]*[+-]?[0-9]+[ \t]*)*")

#: The output of ``mba decode --out`` (and ``decode-*.csv`` of ``mba demo``).
DECODE_CSV = lines_kind("a decode output CSV (rows of 'active indices,created,pruned')",
                        _decode_line)
#: An input stream like ``mba demo`` writes (``inputs.csv``): rows of integers.
INPUT_CSV = lines_kind("a decode input CSV (rows of comma-separated integers)", _input_line)
#: The neuron table of ``mba decode --state-out`` and ``mba demo``'s ``state.json``.
TABLE_JSON = json_kind(f"a neuron table JSON (format {TABLE_FORMAT!r})",
                       lambda d: isinstance(d, dict) and d.get("format") == TABLE_FORMAT)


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
