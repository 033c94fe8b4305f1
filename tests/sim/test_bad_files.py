"""Bad files, generated: the loaders users feed never crash.

Property (``docs/inputs.md``): whatever the bytes of a scenario TOML, a decode CSV, an
agent configuration TOML, a checkpoint ``.npz`` or a sweep file, the loader either loads it or
raises
its one user-facing error (:class:`~sim.world.errors.WorldError` for the world,
:class:`~hdl.contract.errors.MbaError` for the rest), and the ``mba`` command that reads
it either works or prints exactly one ``mba: error: ...`` line (exit status 2), never a
traceback.

The inputs are random bytes and text, and structured mutations of valid files: valid
TOML/JSON with values of the wrong type, missing and unknown keys, huge, negative,
NaN and infinite numbers, unicode, deep nesting; npz archives truncated, with bytes
flipped in their zip members, with wrong, extra, missing, object or oddly typed arrays;
CSV with wrong field counts, non-integers, huge integers, BOMs and every line end.

Hypothesis runs derandomised (the same examples on every run; ``database=None``
writes nothing) with the example counts of ``EXAMPLES``.
"""

import copy
import struct
import io
import json
import zipfile

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings, strategies as st
from hypothesis.extra import numpy as hnp

from firmware import AgentConfig, load_checkpoint, load_config, restore, save_checkpoint
from hdl.contract.errors import MbaError
from sim.cli import main
from sim.cosim.backends import make_agent
from sim.cosim.stream import read_inputs
from sim.world.errors import WorldError
from sim.world.scenario import load_scenario

#: Examples per test: loader called directly / through the ``mba`` command.
EXAMPLES = {"direct": 500, "cli": 60}


def hsettings(kind):
    return settings(max_examples=EXAMPLES[kind], deadline=None, derandomize=True,
                    database=None, print_blob=False,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow,
                                           HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])


def assert_one_line_or_success(rc, capsys):
    """``mba`` worked (0), or said what is wrong in one ``mba: error:`` line (2)."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if rc == 0:
        assert "mba: error:" not in err
        return
    assert rc == 2, (rc, err)
    assert err.count("mba: error: ") == 1 and err.endswith("\n"), err
    last = err[:-1].split("\n")[-1]           # (a progress bar may come before it)
    assert last.startswith("mba: error: "), err


# ---------------------------------------------------------------------- values
#: Numbers at the edges: huge (beyond float, beyond int64), negative, tiny, NaN, inf.
EDGE_NUMBERS = st.sampled_from([
    0, -1, 1, 2, 3, 7, 16, 660, 2 ** 31, 2 ** 63, -2 ** 63 - 1, 2 ** 64, 10 ** 20, 10 ** 400,
    -(10 ** 400), 10 ** 4000, 0.5, -0.5, 1e-300, 5e-324, 1e300, -1e300, 1e308,
    float("nan"), float("inf"), float("-inf")])
EDGE_TEXT = st.sampled_from(["", " ", "a\nb", "\x00", "\u202e", "💥", "é" * 40, "[", "x" * 300,
                             "two_rooms", "goal_seeking", "model", "backward", "PCG64"])
SCALARS = st.one_of(
    EDGE_NUMBERS, st.integers(), st.floats(), st.text(max_size=12), EDGE_TEXT, st.booleans())
TOML_SCALARS = st.one_of(SCALARS, st.datetimes(), st.dates(), st.times())
KEYS = st.one_of(st.text(max_size=6), st.sampled_from(
    ["name", "size", "walls", "boxes", "neurons", "ranges", "seed", "x\ny", "", "🦀"]))


def values(scalars):
    return st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(KEYS, inner, max_size=4)),
        max_leaves=8)


def deep(depth, kind):
    """A value nested ``depth`` levels deep."""
    v = 1
    for _ in range(depth):
        v = [v] if kind == "list" else {"a": v}
    return v


def _paths(doc, prefix=()):
    yield prefix
    items = doc.items() if isinstance(doc, dict) else \
        enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        yield from _paths(v, prefix + (k,))


@st.composite
def mutated(draw, base, scalars):
    """``base`` (nested dicts and lists) with one to three values replaced, deleted,
    added, wrapped or nested deep."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        parent, key = None, None
        node = doc
        for k in path:
            parent, key, node = node, k, node[k]
        op = draw(st.sampled_from(["replace", "replace", "delete", "add", "wrap", "deep"]))
        if op == "add" and isinstance(node, dict):
            node[draw(KEYS)] = draw(values(scalars))
        elif op == "add" and isinstance(node, list):
            node.append(draw(values(scalars)))
        elif parent is None:
            continue
        elif op == "delete":
            del parent[key]
        elif op == "wrap":
            parent[key] = [node] if draw(st.booleans()) else {"value": node}
        elif op == "deep":
            parent[key] = deep(draw(st.sampled_from([5, 30, 120])),
                               draw(st.sampled_from(["list", "table"])))
        else:
            parent[key] = draw(values(scalars))
    return doc


@st.composite
def text_edits(draw, text):
    """``text`` with a few random edits: cuts, insertions, replacements, truncation."""
    for _ in range(draw(st.integers(1, 4))):
        n = len(text)
        i = draw(st.integers(0, n))
        j = draw(st.integers(i, min(n, i + 20)))
        op = draw(st.sampled_from(["cut", "insert", "replace", "truncate"]))
        if op == "truncate":
            text = text[:i]
        elif op == "cut":
            text = text[:i] + text[j:]
        else:
            new = draw(st.one_of(st.text(max_size=8), st.sampled_from(
                ["=", "[", "]", "{", "}", '"', "\n", ",", "nan", "-inf", "1e400", "9" * 5000,
                 "[[", "\ufeff", "\r\n"])))
            text = text[:i] + new + text[j if op == "replace" else i:]
    return text


def toml_dump(doc):
    try:
        return tomli_w.dumps(doc)
    except (TypeError, ValueError, RecursionError):
        return "# not writable as TOML\n" + repr(doc)


def deep_toml(depth, kind):
    return "x = " + ("[" * depth + "]" * depth if kind == "list" else
                     "{a = " * depth + "1" + "}" * depth) + "\n"


def toml_files(base_text, base_doc):
    """Bytes of would-be TOML files: random, edited, structurally mutated, deep."""
    return st.one_of(
        st.binary(max_size=200),
        st.text(max_size=200).map(str.encode),
        text_edits(base_text).map(str.encode),
        mutated(base_doc, TOML_SCALARS).map(lambda d: toml_dump(d).encode()),
        st.builds(lambda d, k, bom: (("\ufeff" if bom else "") + base_text + deep_toml(d, k))
                  .encode(), st.sampled_from([10, 300, 1000, 5000]),
                  st.sampled_from(["list", "table"]), st.booleans()),
        st.builds(lambda b: b"\xef\xbb\xbf" + b, st.just(base_text.encode())),
    )


# ---------------------------------------------------------------------- scenarios
SCENARIO_TEXT = load_scenario("simple_workspace").to_toml()
SCENARIO_DOC = load_scenario("simple_workspace").to_dict()
SCENARIO_FILES = toml_files(SCENARIO_TEXT, SCENARIO_DOC)


@hsettings("direct")
@given(data=SCENARIO_FILES)
def test_load_scenario_raises_only_world_error(tmp_path, data):
    f = tmp_path / "s.toml"
    f.write_bytes(data)
    try:
        load_scenario(f)
    except WorldError as exc:
        assert "\n" not in str(exc) and str(f) in str(exc)


@hsettings("cli")
@given(data=SCENARIO_FILES)
def test_mba_world_reads_any_scenario_file(tmp_path, capsys, data):
    f = tmp_path / "s.toml"
    f.write_bytes(data)
    rc = main(["world", "--scenario", str(f), "--out", str(tmp_path / "x.svg")])
    assert_one_line_or_success(rc, capsys)


# ---------------------------------------------------------------------- decode CSV
FIELDS = st.one_of(
    st.integers(-32768, 32767).map(str), st.integers(-32768, 32767).map(str),
    st.integers(0, 660).map(lambda v: f" {v} "), st.integers().map(str), EDGE_NUMBERS.map(str),
    st.sampled_from(["", " 5 ", "+7", "-0", "1_000", "0x10", "1e3", "3.5", "٣", "9" * 5000,
                     '"1"', '"1,2"', '"', "\x00", "\ufeff1", "1 2", "-", "nan", "32768",
                     "-32769", "0" * 30 + "1"]),
    st.text(max_size=6))
ENDS = st.sampled_from(["\n", "\r\n", "\r"])


@st.composite
def csv_files(draw):
    """Would-be decode CSVs (``dims`` 2 is the default of ``mba decode``)."""
    kind = draw(st.sampled_from(["rows"] * 4 + ["valid"] * 3 + ["bytes", "text"]))
    if kind == "bytes":
        return draw(st.binary(max_size=300))
    if kind == "text":
        return draw(st.text(max_size=300)).encode()
    if kind == "valid":             # integers in range, maybe one bad field
        rows = draw(st.lists(st.lists(st.integers(-32768, 32767).map(str), min_size=2,
                                      max_size=2), min_size=1, max_size=30))
        if draw(st.booleans()):
            row = draw(st.integers(0, len(rows) - 1))
            rows[row][draw(st.integers(0, 1))] = draw(FIELDS)
    else:
        width = draw(st.sampled_from([2, 2, 1, 3]))
        row = st.one_of(st.lists(FIELDS, min_size=width, max_size=width),
                        st.lists(FIELDS, max_size=width + 2), st.just([]))
        rows = draw(st.lists(row, max_size=12))
    end = draw(ENDS)
    text = end.join(",".join(r) for r in rows) + (end if draw(st.booleans()) else "")
    if draw(st.booleans()):
        text = "\ufeff" + text
    encoding = draw(st.sampled_from(["utf-8"] * 6 + ["utf-16", "latin-1"]))
    return text.encode(encoding, errors="replace")


@hsettings("direct")
@given(data=csv_files(), dims=st.integers(1, 8))
def test_read_inputs_raises_only_mba_error(tmp_path, data, dims):
    f = tmp_path / "in.csv"
    f.write_bytes(data)
    try:
        rows = read_inputs(f, dims)
    except MbaError as exc:
        assert "\n" not in str(exc) and str(f) in str(exc)
    else:
        assert rows and all(len(r) == dims for r in rows)
        assert all(-32768 <= v <= 32767 for r in rows for v in r)


@hsettings("cli")
@given(data=csv_files())
def test_mba_decode_reads_any_csv(tmp_path, capsys, data):
    f = tmp_path / "in.csv"
    f.write_bytes(data)
    rc = main(["decode", "--input", str(f), "--out", str(tmp_path / "out.csv"),
               "--neurons", "16"])
    assert_one_line_or_success(rc, capsys)


def test_csv_accepts_bom_crlf_and_spaces(tmp_path):
    f = tmp_path / "in.csv"
    f.write_bytes(b"\xef\xbb\xbf1, 2\r\n\r\n-3,+4\r\n")
    assert read_inputs(f, 2) == [[1, 2], [-3, 4]]
    f.write_bytes(b"1,99999999999999999999999\n")
    with pytest.raises(MbaError, match="in.csv:1: '99999999999999999999999' is outside"):
        read_inputs(f, 2)
    f.write_bytes(b"1,2\n\xff\n")
    with pytest.raises(MbaError, match="in.csv:2: not UTF-8"):
        read_inputs(f, 2)


# ---------------------------------------------------------------------- configuration
CONFIG_DOC = AgentConfig().to_dict()
CONFIG_DOC["modules"] = {"goal_seeking": {"neurons": 32, "ranges": [[-90, 90], [-40, 40]],
                                          "lfsr_seed": 7}}
CONFIG_TEXT = tomli_w.dumps(CONFIG_DOC)
CONFIG_FILES = toml_files(CONFIG_TEXT, CONFIG_DOC)


@hsettings("direct")
@given(data=CONFIG_FILES)
def test_load_config_raises_only_mba_error(tmp_path, data):
    f = tmp_path / "c.toml"
    f.write_bytes(data)
    try:
        make_agent("model", load_config(f))      # loaded, and every module resolves
    except MbaError as exc:
        assert "\n" not in str(exc) and str(f) in str(exc)


@hsettings("cli")
@given(data=CONFIG_FILES)
def test_mba_train_reads_any_config(tmp_path, capsys, data):
    f = tmp_path / "c.toml"
    f.write_bytes(data)
    rc = main(["train", "--scenario", "open_place", "--episodes", "1", "--max-steps", "3",
               "--config", str(f), "--out", str(tmp_path / "ck.npz"), "--quiet"])
    assert_one_line_or_success(rc, capsys)


def test_config_edge_cases(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[learning]\nbeta = " + "9" * 400 + "\n")
    with pytest.raises(MbaError, match=r"beta = <an integer of 400 digits> is not allowed"):
        load_config(f)
    f.write_text("seed = " + "9" * 5000 + "\n")
    with pytest.raises(MbaError, match="not valid TOML here: Exceeds the limit"):
        load_config(f)
    f.write_text(deep_toml(2000, "list"))
    with pytest.raises(MbaError, match="nested too deeply"):
        load_config(f)
    f.write_bytes(b"\xef\xbb\xbfseed = 3\n")
    assert load_config(f).seed == 3


# ---------------------------------------------------------------------- checkpoints
def _npz(arrays, compressed=False):
    buf = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buf, **arrays)
    return buf.getvalue()


def _base_checkpoint():
    import tempfile
    from pathlib import Path
    agent = make_agent("model", AgentConfig().with_learning(neurons=16))
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "good.npz"
        save_checkpoint(path, agent, {"episodes": 1, "seed": 0, "history": []})
        raw = path.read_bytes()
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    return raw, arrays, json.loads(str(arrays["meta"]))


CK_RAW, CK_ARRAYS, CK_META = _base_checkpoint()
JSON_SCALARS = st.one_of(SCALARS, st.none())
DTYPES = st.sampled_from(["<i8", ">i8", "u8", "i1", "u2", "f8", ">f4", "f2", "c16", "?",
                          "U3", "S2", "M8[s]", "m8[s]"])


@st.composite
def arrays_of_any_kind(draw):
    return draw(hnp.arrays(np.dtype(draw(DTYPES)),
                           hnp.array_shapes(min_dims=0, max_dims=3, max_side=20)))


@st.composite
def checkpoint_files(draw):
    kind = draw(st.sampled_from(["bytes", "truncated", "flipped", "arrays", "arrays",
                                 "meta", "meta", "meta text", "compressed flipped"]))
    if kind == "bytes":
        return draw(st.binary(max_size=300))
    if kind == "truncated":
        return CK_RAW[:draw(st.integers(0, len(CK_RAW)))]
    if kind in ("flipped", "compressed flipped"):
        raw = bytearray(CK_RAW if kind == "flipped" else _npz(CK_ARRAYS, compressed=True))
        for _ in range(draw(st.integers(1, 6))):
            i = draw(st.integers(0, len(raw) - 1))
            raw[i] = draw(st.integers(0, 255))
        return bytes(raw)
    arrays = dict(CK_ARRAYS)
    if kind == "arrays":
        for _ in range(draw(st.integers(1, 3))):
            key = draw(st.sampled_from(sorted(arrays) + ["extra", "meta"]))
            op = draw(st.sampled_from(["replace", "delete", "object", "same shape"]))
            if op == "delete":
                arrays.pop(key, None)
            elif op == "object":
                arrays[key] = np.array([{"a": 1}, None], dtype=object)
            elif op == "same shape" and key in arrays:
                shape = arrays[key].shape
                arrays[key] = draw(hnp.arrays(np.dtype(draw(DTYPES)), shape))
            else:
                arrays[key] = draw(arrays_of_any_kind())
        return _npz(arrays, compressed=draw(st.booleans()))
    if kind == "meta":
        meta = draw(mutated(CK_META, JSON_SCALARS))
        text = json.dumps(meta)
    else:
        text = draw(text_edits(json.dumps(CK_META)))
        if draw(st.booleans()):
            text = "[" * 100000 + "]" * 100000
    arrays["meta"] = np.array(text)
    return _npz(arrays, compressed=draw(st.booleans()))


@hsettings("direct")
@given(data=checkpoint_files())
def test_load_checkpoint_raises_only_mba_error(tmp_path, data):
    f = tmp_path / "ck.npz"
    f.write_bytes(data)
    try:
        ck = load_checkpoint(f)
        restore(make_agent("model", ck.config), ck)
    except MbaError as exc:
        assert "\n" not in str(exc) and str(f) in str(exc)


@hsettings("cli")
@given(data=checkpoint_files())
def test_mba_run_reads_any_checkpoint(tmp_path, capsys, data):
    f = tmp_path / "ck.npz"
    f.write_bytes(data)
    rc = main(["run", "--scenario", "open_place", "--checkpoint", str(f), "--steps", "2",
               "--out", str(tmp_path / "run")])
    assert_one_line_or_success(rc, capsys)


def test_checkpoint_never_unpickles(tmp_path):
    arrays = dict(CK_ARRAYS)
    arrays["goal_seeking.v"] = np.array([object()] * 16, dtype=object)
    f = tmp_path / "ck.npz"
    f.write_bytes(_npz(arrays))
    with pytest.raises(MbaError, match=r"'goal_seeking.v' holds Python objects.*never unpickled"):
        load_checkpoint(f)


def test_checkpoint_edge_cases(tmp_path):
    f = tmp_path / "ck.npz"
    for change, words in [
            (lambda m: m["modules"][0].update(dims=10 ** 18), "module entry 0 is malformed"),
            (lambda m: m["modules"][0].update(children=5), "children must be a list"),
            (lambda m: m["info"].update(seed=-1), "info seed = -1 is not allowed"),
            (lambda m: m["info"].update(episodes="many"), "info episodes"),
            (lambda m: m["modules"][0]["rng"]["state"].update(state=2 ** 200),
             "no valid noise generator state"),
            (lambda m: m["config"]["learning"].update(beta=10 ** 400), "beta")]:
        meta = copy.deepcopy(CK_META)
        change(meta)
        f.write_bytes(_npz({**CK_ARRAYS, "meta": np.array(json.dumps(meta))}))
        with pytest.raises(MbaError, match=words):
            load_checkpoint(f)
    raw = bytearray(_npz(CK_ARRAYS, compressed=True))
    # flip a byte inside the compressed data of the largest member (not in a header)
    with zipfile.ZipFile(io.BytesIO(bytes(raw))) as z:
        info = max(z.infolist(), key=lambda i: i.compress_size)
    name_len, extra_len = struct.unpack("<HH", raw[info.header_offset + 26:
                                                   info.header_offset + 30])
    data_at = info.header_offset + 30 + name_len + extra_len
    raw[data_at + info.compress_size // 2] ^= 0xFF
    f.write_bytes(bytes(raw))
    with pytest.raises(MbaError, match="corrupt"):
        load_checkpoint(f)
    with zipfile.ZipFile(f, "w") as z:          # an array header a petabyte big: not read
        for key, a in CK_ARRAYS.items():
            if key != "goal_seeking.v":
                z.writestr(f"{key}.npy", _npz_member(a))
        header = {"descr": "<f8", "fortran_order": False, "shape": (10 ** 14,)}
        z.writestr("goal_seeking.v.npy", _npy_header(header))
    with pytest.raises(MbaError, match=r"'goal_seeking.v' has shape \(100000000000000,\)"):
        load_checkpoint(f)


def _npz_member(a):
    buf = io.BytesIO()
    np.lib.format.write_array(buf, a, allow_pickle=False)
    return buf.getvalue()


def _npy_header(d):
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, d)
    return buf.getvalue()


# ---------------------------------------------------------------------- sweep files
SWEEP_DOC = {"sweep": {"description": "d", "seeds": [0, 3], "starts": 2,
                       "policies": ["arm", "grid:4", "reference"], "backends": ["model"],
                       "learning": [True, False]},
             "protocol": {"start_jitter": [15.0, 8.0], "noise_sigma": 2.0, "dropout": 0.02},
             "scenario": [{"name": "open_place", "episodes": 2},
                          {"family": "rooms", "train_maps": [0, 3], "test_maps": [10, 12],
                           "episodes": 3, "starts": 1}],
             "grid": {"learning.t_min": [0.03, 0.05], "episodes": [1, 2]},
             "point": [{"modules.cruise.neurons": 64, "senses.rho1": 120.0}]}
SWEEP_TEXT = tomli_w.dumps(SWEEP_DOC)
SWEEP_FILES = toml_files(SWEEP_TEXT, SWEEP_DOC)


@hsettings("direct")
@given(data=SWEEP_FILES)
def test_load_sweep_raises_only_mba_error(tmp_path, data):
    from sim.sweep import load_sweep
    f = tmp_path / "sweep.toml"
    f.write_bytes(data)
    try:
        load_sweep(f).runs()                   # read, checked, and expanded
    except MbaError as exc:
        assert "\n" not in str(exc) and str(f) in str(exc)


# ---------------------------------------------------------------------- agent declarations
DECLARATION_TEXT = open("examples/corridor_following.toml").read()
DECLARATION_DOC = __import__("tomllib").loads(DECLARATION_TEXT)
DECLARATION_FILES = toml_files(DECLARATION_TEXT, DECLARATION_DOC)
#: A sensation with every reading and angle at once, to evaluate what a file declares.
PROBE = __import__("firmware").Sensation((60.0, 100.0, 660.0, 250.0, 300.0, 20.0, 660.0, 0.0),
                                         -30.0, 400.0, 10.0)


@hsettings("direct")
@given(data=DECLARATION_FILES)
def test_load_declaration_raises_only_mba_error(tmp_path, data):
    """Whatever a declaration file holds, it loads and every module it declares
    computes its inputs, reward and oracle (numbers) on a sensation, or it is one line."""
    from firmware.declaration import load_declaration
    from firmware.template import Moment
    f = tmp_path / "agent.toml"
    f.write_bytes(data)
    try:
        d = load_declaration(f)
    except MbaError as exc:
        assert "\n" not in str(exc) and str(f) in str(exc)
        return
    senses = AgentConfig().senses
    make_agent("model", None, d)                   # every module resolves its shape
    for m in d.modules:
        assert all(isinstance(x, (int, float)) for x in m.inputs(PROBE, senses))
        before, after = Moment(PROBE, 1.0), Moment(PROBE, -1.0 if m.judges == "choice" else None)
        assert m.reward(before, after, senses) in (0.0, -1.0)
        if m.oracle is not None:
            assert isinstance(m.oracle(PROBE, senses), (int, float))


@hsettings("cli")
@given(data=DECLARATION_FILES)
def test_mba_run_reads_any_declaration(tmp_path, capsys, data):
    f = tmp_path / "agent.toml"
    f.write_bytes(data)
    rc = main(["run", "--scenario", "open_place", "--agent", str(f), "--steps", "3",
               "--out", str(tmp_path / "run"), "--force"])
    assert_one_line_or_success(rc, capsys)
