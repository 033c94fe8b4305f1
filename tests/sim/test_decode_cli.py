"""`mba decode`: the CSV contract, its errors, and byte-identical output on every backend."""

import json

import numpy as np
import pytest

from sim.cli import main
from hdl.flow.tools import verilator_env


@pytest.fixture(scope="module")
def stream(tmp_path_factory):
    d = tmp_path_factory.mktemp("decode")
    rng = np.random.default_rng(7)
    # four well-separated clusters of (distance, angle)-like raw readings
    centres = np.array([[100, -30], [500, -30], [100, 30], [500, 30]])
    x = centres[rng.integers(0, 4, 150)] + rng.normal(0, 6, (150, 2))
    uniform = np.stack([rng.integers(0, 661, 50), rng.integers(-40, 41, 50)], axis=1)
    rows = np.concatenate([x.astype(int), uniform])
    path = d / "in.csv"
    path.write_text("".join(f"{a},{b}\n" for a, b in rows))
    return d, path


def run(d, path, backend, *extra):
    out = d / f"{backend}.csv"
    state = d / f"{backend}.json"
    assert main(["decode", "--backend", backend, "--input", str(path), "--out", str(out),
                 "--state-out", str(state), "--neurons", "32", "--lanes", "2", *extra]) == 0
    return out.read_bytes(), state.read_bytes()


def test_output_format_and_clusters(stream):
    d, path = stream
    out, state = run(d, path, "model")
    lines = out.decode().splitlines()
    assert len(lines) == 200
    first = lines[0].split(",")
    assert first == ["0", "0", "-1"]                       # neuron 0 created and active
    table = json.loads(state)
    assert table["format"] == "mba-arm-table" and table["version"] == 1
    # four clusters (auto range over the data): a handful of neurons before the noise
    created = [int(l.split(",")[1]) for l in lines[:150] if l.split(",")[1] != "-1"]
    assert 4 <= len(created) <= 12


@pytest.mark.parametrize("backend", ["amaranth", "icarus",
                                     pytest.param("verilator", marks=pytest.mark.slow)])
def test_byte_identical_to_the_model(stream, backend):
    if backend == "verilator" and verilator_env() is None:
        pytest.skip("the verilator wheel is not installed")
    d, path = stream
    assert run(d, path, backend) == run(d, path, "model")


def test_bad_input_gets_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    out = tmp_path / "out.csv"
    out.write_text("keep me\n")
    for text, msg in [("1,2\n3\n", "bad.csv:2: expected 2 comma-separated integers"),
                      ("1,2\n3,x\n", "bad.csv:2: not an integer"),
                      ("1,99999\n", "bad.csv:1: 99999 is outside the raw input range"),
                      ("", "no input rows")]:
        bad.write_text(text)
        assert main(["decode", "--input", str(bad), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert msg in err and err.count("\n") == 1
    assert main(["decode", "--input", str(tmp_path / "none.csv"), "--out", str(out)]) == 2
    assert "cannot read" in capsys.readouterr().err
    bad.write_text("1,2\n")
    assert main(["decode", "--input", str(bad), "--out", str(out), "--range", "5:1"]) == 2
    assert "LOW < HIGH" in capsys.readouterr().err
    assert main(["decode", "--input", str(bad), "--out", str(out), "--backend", "x"]) == 2
    assert "unknown backend 'x'" in capsys.readouterr().err
    assert out.read_text() == "keep me\n"                  # nothing already written lost
