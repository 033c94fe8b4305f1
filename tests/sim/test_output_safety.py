"""No command destroys a user's file (``docs/inputs.md``, "The overwrite rule").

For every output option of every command: an existing file that is not that option's
own kind of output is refused with one ``mba: error:`` line and left byte-identical,
and nothing else is written; with ``--force`` it is written over; and the command's own
previous output is written over without ``--force``.
"""

import hashlib
import json
import os
from pathlib import Path

import pytest

from hdl.contract.errors import MbaError
from hdl.contract.fileio import (GIF, PICTURE, PNG, SVG, VCD, VERILOG, check_output_dir,
                                 check_overwrite)
from sim.cli import main

FOREIGN = b"my notes: do not lose them\n"


def _decode_input(t):
    f = t / "in.csv"
    f.write_text("0,0\n300,400\n600,100\n10,650\n")
    return str(f)


def _fake_synthesise(monkeypatch):
    """The synthesis itself is tested elsewhere (tests/hdl/test_fpga.py); here only
    where its outputs go, so yosys is replaced by a stub of the same outputs."""
    import hdl.flow.synth as synth

    def fake(text, top, *, widelut=False, workdir=None, keep=None):
        if keep is not None:
            Path(keep).write_text('{\n  "creator": "Yosys 0.70 (stub)",\n  "modules": {}\n}\n')
        zero = {k: 0 for k in ("luts", "ffs", "mult18x18", "ramb16")}
        return synth.SynthReport(top=top, flow="stub", cells={}, lut=0, lutram_luts=0,
                                 luts=0, ffs=0, muxf=0, carry=0, mult18x18=0, ramb16=0,
                                 lut_levels=0, critical_path=[], device={}, use=zero)
    monkeypatch.setattr(synth, "synthesise", fake)


TRAIN = ["train", "--scenario", "open_place", "--episodes", "1", "--max-steps", "2", "--quiet"]
RUN = ["run", "--scenario", "open_place", "--steps", "2"]
WORLD = ["world", "--scenario", "open_place"]
DRIVE = WORLD + ["--out", "{t}/w.png", "--drive", "--max-steps", "5"]
DEMO_FILES = ["demo/inputs.csv", "demo/decode-model.csv", "demo/decode-amaranth.csv",
              "demo/state.json", "demo/arm_decoder.v"]

#: (id, argv with {t} for the directory and {in} for a decode input, the files that
#: option writes, relative to {t}).
CASES = [
    ("train --out", TRAIN + ["--out", "{t}/ck.npz"], ["ck.npz"]),
    ("run --out", RUN + ["--out", "{t}/run"],
     ["run/summary.json", "run/trace.csv", "run/trajectory.png"]),
    ("run --out --waves", ["run", "--scenario", "open_place", "--steps", "1", "--backend",
                           "amaranth", "--config", "{small}", "--waves", "--out", "{t}/run"],
     ["run/waves.0.vcd", "run/waves.4.vcd"]),
    ("world --out png", WORLD + ["--out", "{t}/w.png"], ["w.png"]),
    ("world --out svg", WORLD + ["--out", "{t}/w.svg"], ["w.svg"]),
    ("world --gif", DRIVE + ["--gif", "{t}/w.gif"], ["w.gif"]),
    ("world --metrics", DRIVE + ["--metrics", "{t}/m.json"], ["m.json"]),
    ("verilog -o", ["verilog", "--neurons", "4", "-o", "{t}/d.v"], ["d.v"]),
    ("synth --json", ["synth", "--neurons", "4", "--json", "{t}/r.json"], ["r.json"]),
    ("synth --netlist", ["synth", "--neurons", "4", "--netlist", "{t}/n.json"], ["n.json"]),
    ("build --out", ["build", "--platform", "atlys", "--decoders", "1", "--neurons", "16",
                     "--out", "{t}/plan"],
     ["plan/mba_top.v", "plan/build_mba_top.json"]),
    ("decode --out", ["decode", "--input", "{in}", "--out", "{t}/o.csv"], ["o.csv"]),
    ("decode --state-out", ["decode", "--input", "{in}", "--out", "{t}/o.csv",
                            "--state-out", "{t}/s.json"], ["s.json"]),
    ("decode --waves", ["decode", "--backend", "amaranth", "--neurons", "4", "--input", "{in}",
                        "--out", "{t}/o.csv", "--waves", "{t}/w.vcd"], ["w.vcd"]),
    ("demo --out", ["demo", "--rows", "12", "--out", "{t}/demo"], DEMO_FILES),
    ("evaluate --out", ["evaluate", "--scenario", "open_place", "--episodes", "0", "--seeds",
                        "1", "--starts", "1", "--out", "{t}/ev"],
     ["ev/runs.csv", "ev/summary.json"]),
    ("scenarios --generate --out", ["scenarios", "--generate", "corridors", "--seed", "0",
                                    "--out", "{t}/map.toml"], ["map.toml"]),
]
IDS = [c[0] for c in CASES]


def argv_of(case, t):
    _, argv, _ = case
    inp = _decode_input(t) if any("{in}" in a for a in argv) else None
    small = t / "small.toml"                     # small decoders: a faster RTL run
    small.write_text("[learning]\nneurons = 8\n")
    return [a.replace("{t}", str(t)).replace("{in}", str(inp)).replace("{small}", str(small))
            for a in argv]


def snapshot(t):
    """Every file under ``t``: path -> SHA-256 of its bytes."""
    return {str(p.relative_to(t)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(t.rglob("*")) if p.is_file()}


@pytest.fixture
def t(tmp_path, monkeypatch):
    _fake_synthesise(monkeypatch)
    return tmp_path


@pytest.mark.parametrize("case,target", [(c, f) for c in CASES for f in c[2]],
                         ids=[f"{c[0]}:{Path(f).name}" for c in CASES for f in c[2]])
def test_a_foreign_file_is_refused_and_kept(t, capsys, case, target):
    argv = argv_of(case, t)
    victim = t / target
    victim.parent.mkdir(parents=True, exist_ok=True)
    victim.write_bytes(FOREIGN)
    before = snapshot(t)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mba: error: "), err
    assert "refusing to overwrite" in err and victim.name in err and "--force" in err, err
    assert victim.read_bytes() == FOREIGN
    assert snapshot(t) == before                  # nothing at all was written


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_force_writes_and_own_output_is_rewritten(t, capsys, case):
    argv = argv_of(case, t)
    for target in case[2]:
        (t / target).parent.mkdir(parents=True, exist_ok=True)
        (t / target).write_bytes(FOREIGN)
    assert main(argv + ["--force"]) == 0, capsys.readouterr().err
    for target in case[2]:
        assert (t / target).read_bytes() != FOREIGN, target
        os.utime(t / target, ns=(0, 0))          # to see it written again
    assert main(argv) == 0, capsys.readouterr().err    # its own output: no --force needed
    for target in case[2]:
        assert (t / target).stat().st_mtime_ns != 0, target


@pytest.mark.parametrize("argv", [
    RUN + ["--out", "{t}/f"], ["build", "--platform", "atlys", "--out", "{t}/f"],
    ["demo", "--rows", "5", "--out", "{t}/f"]], ids=["run", "build", "demo"])
def test_a_file_where_a_directory_is_expected_is_an_error(t, capsys, argv):
    (t / "f").write_bytes(FOREIGN)
    for force in ([], ["--force"]):
        assert main([a.replace("{t}", str(t)) for a in argv] + force) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "is a file; allowed: a directory" in err, err
        assert (t / "f").read_bytes() == FOREIGN and snapshot(t) == {"f": snapshot(t)["f"]}


@pytest.mark.parametrize("argv", [
    TRAIN + ["--out", "{t}/d"], ["verilog", "--neurons", "4", "-o", "{t}/d"],
    WORLD + ["--out", "{t}/d.png"]], ids=["train", "verilog", "world"])
def test_a_directory_where_a_file_is_expected_is_an_error(t, capsys, argv):
    d = t / ("d.png" if "world" in argv else "d")
    d.mkdir()
    assert main([a.replace("{t}", str(t)) for a in argv] + ["--force"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a directory" in err, err


def test_decode_will_not_replace_its_input(t, capsys):
    inp = _decode_input(t)
    before = Path(inp).read_bytes()
    assert main(["decode", "--input", inp, "--out", inp]) == 2
    assert "is the --input file" in capsys.readouterr().err
    assert Path(inp).read_bytes() == before


def test_bad_input_is_reported_before_a_refusal(t, capsys):
    out = t / "ck.npz"
    out.write_bytes(FOREIGN)
    assert main(TRAIN + ["--scenario", "nowhere", "--out", str(out)]) == 2
    assert "nowhere" in capsys.readouterr().err
    (t / "summary.json").write_bytes(FOREIGN)
    assert main(RUN + ["--scenario", "nowhere", "--out", str(t)]) == 2
    assert "nowhere" in capsys.readouterr().err
    assert main(RUN + ["--out", str(t)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert out.read_bytes() == FOREIGN and (t / "summary.json").read_bytes() == FOREIGN


def test_recognisers(tmp_path):
    from firmware.checkpoint import CHECKPOINT_KIND
    from sim.cosim.stream import DECODE_CSV, INPUT_CSV, TABLE_JSON
    f = tmp_path / "f"
    for data, yes, no in [
            (b"\x89PNG\r\n\x1a\nrest", [PNG, PICTURE], [SVG, GIF, VERILOG]),
            (b'<?xml version="1.0"?>\n<svg xmlns="x"></svg>', [SVG, PICTURE], [PNG]),
            (b"GIF89a...", [GIF], [PNG]),
            (b"/* Generated by Yosys 0.70 */\nmodule m;\nendmodule\n", [VERILOG], [SVG]),
            (b"$comment Generated by Amaranth $end\n$timescale 1 fs $end\n", [VCD], [VERILOG]),
            (b"0 1,1,-1\n,-1,-1\n", [DECODE_CSV], [INPUT_CSV, TABLE_JSON]),
            (b"1,2\n-3, 4\n", [INPUT_CSV], [DECODE_CSV]),
            (json.dumps({"format": "mba-arm-table"}).encode(), [TABLE_JSON], [DECODE_CSV]),
            (b"PK\x03\x04 not a zip", [], [CHECKPOINT_KIND]),
            (b"", [], [PNG, SVG, GIF, VERILOG, VCD, DECODE_CSV, INPUT_CSV, TABLE_JSON,
                       CHECKPOINT_KIND]),
            (FOREIGN, [], [PNG, SVG, GIF, VERILOG, VCD, DECODE_CSV, INPUT_CSV, TABLE_JSON])]:
        f.write_bytes(data)
        for kind in yes:
            assert kind.recognises(f), (data, kind.what)
        for kind in no:
            assert not kind.recognises(f), (data, kind.what)


def test_the_mechanism(tmp_path):
    f = tmp_path / "x.png"
    check_overwrite(f, PNG)                               # new: fine
    f.write_bytes(FOREIGN)
    with pytest.raises(MbaError, match=r"--out .*x.png: refusing to overwrite an existing "
                                       r"file that is not a PNG picture; allowed: .*--force"):
        check_overwrite(f, PNG)
    check_overwrite(f, PNG, force=True)
    f.write_bytes(b"\x89PNG\r\n\x1a\n")
    check_overwrite(f, PNG)
    check_output_dir(tmp_path / "new", {"x.png": PNG})
    check_output_dir(tmp_path, {"other.png": PNG})        # x.png is not written: fine
    with pytest.raises(MbaError, match="is a file; allowed: a directory"):
        check_output_dir(f, {}, force=True)
    (tmp_path / "a.vcd").write_bytes(FOREIGN)
    with pytest.raises(MbaError, match=r"refusing to overwrite .*a.vcd, an existing file"):
        check_output_dir(tmp_path, {"*.vcd": VCD})
    link = tmp_path / "dangling.png"
    link.symlink_to(tmp_path / "nowhere")
    with pytest.raises(MbaError, match="refusing"):
        check_overwrite(link, PNG)
