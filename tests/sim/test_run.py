"""`mba run`: the closed loop on every backend, in lockstep: the same scenario, seed and
checkpoint give the same decoder trace digest and the same trajectory."""

import json

import pytest

from sim.cli import main
from sim.run import run


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("ckpt") / "two_rooms.npz"
    assert main(["train", "--scenario", "two_rooms", "--episodes", "3", "--seed", "2",
                 "--out", str(path), "--quiet"]) == 0
    return path


def test_model_and_icarus_in_lockstep(checkpoint, tmp_path):
    runs = {}
    for backend in ("model", "icarus"):
        out = tmp_path / backend
        runs[backend] = run("two_rooms", backend, seed=3, checkpoint=checkpoint, steps=40,
                            out_dir=out, progress=False)
        assert (out / "trajectory.png").stat().st_size > 1000
        assert json.loads((out / "summary.json").read_text()) == runs[backend]
    m, i = runs["model"], runs["icarus"]
    assert m["decoder_trace_sha256"] == i["decoder_trace_sha256"]
    assert m["decodes"] == i["decodes"] > 40
    for key in ("steps", "bumps", "path_length_cm", "final_goal_distance_cm", "categories"):
        assert m[key] == i[key]
    trace_m = (tmp_path / "model" / "trace.csv").read_text()
    assert trace_m == (tmp_path / "icarus" / "trace.csv").read_text()
    assert i["cycles_per_step"] > 0 and i["bus_accesses_per_step"] > 0


def test_summary_keys(tmp_path):
    s = run("open_place", "model", seed=1, steps=30, out_dir=tmp_path, progress=False)
    for key in ("scenario", "backend", "seed", "task", "reached_goal", "steps", "bumps",
                "path_length_cm", "min_clearance_cm", "final_goal_distance_cm", "categories",
                "decoder_trace_sha256", "wall_s", "steps_per_s"):
        assert key in s
    head = (tmp_path / "trace.csv").read_text().splitlines()[0].split(",")
    assert head[:7] == ["step", "x_cm", "y_cm", "heading_deg", "phi_deg", "alpha_deg",
                        "goal_distance_cm"]
    assert "urf_A_cm" in head and "goal_seeking_y" in head


def test_run_errors(tmp_path, capsys):
    assert main(["run", "--scenario", "two_rooms", "--backend", "fpga", "--out",
                 str(tmp_path)]) == 2
    assert "unknown backend 'fpga'" in capsys.readouterr().err
    assert main(["run", "--scenario", "two_rooms", "--checkpoint", str(tmp_path / "no.npz"),
                 "--out", str(tmp_path)]) == 2
    assert "no such checkpoint file" in capsys.readouterr().err
    assert main(["run", "--scenario", "nowhere", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.parametrize("backend,rewrite,words", [
    ("verilator", "gated", "the gated rewrite is for Icarus only"),
    ("icarus", "fast", "unknown Verilog rewrite 'fast'; allowed: exact, proven, gated"),
])
def test_sim_verilog_errors(tmp_path, capsys, backend, rewrite, words):
    rc = main(["run", "--scenario", "open_place", "--backend", backend, "--steps", "5",
               "--sim-verilog", rewrite, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and words in err, err
