"""Declared agents end to end (docs/agents.md): the seven-module example trained, run on
the model and on Verilator in lockstep, its coprocessor the one ``mba verilog --agent``
writes; ``mba synth --agent`` says whether it fits."""

import hashlib
import json
import shutil
from pathlib import Path

import pytest

from hdl.flow.tools import verilator_env
from sim.cli import main

ROOT = Path(__file__).resolve().parents[2]
SEVEN = "examples/corridor_following.toml"


@pytest.fixture(scope="module")
def seven(tmp_path_factory):
    path = tmp_path_factory.mktemp("seven") / "seven.npz"
    assert main(["train", "--agent", SEVEN, "--scenario", "two_rooms", "--episodes", "3",
                 "--seed", "2", "--out", str(path), "--quiet"]) == 0
    return path


@pytest.mark.slow
def test_seven_modules_on_seven_decoders_on_verilator_in_lockstep(seven, tmp_path):
    """The checkpoint brings its declaration: no --agent needed (giving it is the same)."""
    if verilator_env() is None:
        pytest.skip("the verilator wheel is not installed")
    runs = {}
    for backend, extra in (("model", []), ("verilator", ["--agent", SEVEN,
                                                          "--sim-verilog", "exact"])):
        out = tmp_path / backend
        assert main(["run", "--scenario", "two_rooms", "--backend", backend, "--checkpoint",
                     str(seven), "--seed", "3", "--steps", "60", "--out", str(out),
                     *extra]) == 0
        runs[backend] = json.loads((out / "summary.json").read_text())
    m, v = runs["model"], runs["verilator"]
    assert m["agent"] == v["agent"] == "corridor_following"
    assert list(v["categories"]) == ["goal_seeking", "obstacle_avoiding", "vacancy_pursuing",
                                     "cruise", "corridor_following", "travel",
                                     "safety_ensurance"]
    assert m["decoder_trace_sha256"] == v["decoder_trace_sha256"]
    assert m["decodes"] == v["decodes"] > 60 and m["categories"] == v["categories"]
    assert (tmp_path / "model" / "trace.csv").read_text() == \
        (tmp_path / "verilator" / "trace.csv").read_text()
    # the simulated file is mba verilog's, byte for byte
    verilog = tmp_path / "cop.v"
    assert main(["verilog", "--top", "coprocessor", "--agent", SEVEN, "-o", str(verilog)]) == 0
    sha = hashlib.sha256(verilog.read_bytes()).hexdigest()
    assert v["verilog_sha256"] == v["simulated_sha256"] == sha
    assert v["simulated_verilog"] == "exact"


def test_verilog_of_an_agent_has_a_decoder_per_module_in_its_shape(tmp_path, capsys):
    text = open(SEVEN).read().replace(
        'name = "travel"\nkind = "composition"',
        'name = "travel"\nkind = "composition"\nlearning = { neurons = 32 }')
    agent = tmp_path / "small.toml"
    agent.write_text(text)
    out = tmp_path / "cop.v"
    assert main(["verilog", "--top", "coprocessor", "--agent", str(agent), "-o", str(out)]) == 0
    said = capsys.readouterr().out
    assert "mba_coprocessor of 7 decoders for the agent corridor_following" in said
    assert ("(5 x N=128 n=2 W=8 L=1 F_C=8; 1 x N=32 n=2 W=8 L=1 F_C=8; 1 x N=128 n=2 W=8 "
            "L=1 F_C=8)") in said
    from firmware.declaration import load_declaration
    from hdl.contract.params import DecoderParams
    from hdl.flow.verilog import coprocessor_verilog
    shapes = [DecoderParams(neurons=32) if m.name == "travel" else DecoderParams()
              for m in load_declaration(agent).modules]
    assert out.read_text() == coprocessor_verilog(shapes, name="mba_coprocessor")
    # the paper's MBA is the default coprocessor, byte for byte
    assert main(["verilog", "--top", "coprocessor", "--agent", "mba", "-o",
                 str(tmp_path / "a.v")]) == 0
    assert main(["verilog", "--top", "coprocessor", "-o", str(tmp_path / "b.v")]) == 0
    assert (tmp_path / "a.v").read_bytes() == (tmp_path / "b.v").read_bytes()


@pytest.mark.parametrize("argv,words", [
    (["verilog", "--agent", SEVEN, "-o", "x.v"], "--agent applies to --top coprocessor"),
    (["verilog", "--top", "coprocessor", "--agent", SEVEN, "--decoders", "3", "-o", "x.v"],
     "--agent gives one decoder per declared module; drop --decoders"),
    (["synth", "--top", "coprocessor", "--agent", SEVEN, "--neurons", "64"],
     "drop --neurons"),
    (["build", "--platform", "xc2v2000", "--out", "plan", "--config", "c.toml"],
     "--config sets the decoders of an agent's coprocessor; give --agent with it"),
    (["verilog", "--top", "coprocessor", "--agent", "nine", "-o", "x.v"],
     "agent 'nine' is not allowed"),
    (["verilog", "--top", "coprocessor", "--agent", "mba", "--config", "c.toml", "-o", "x.v"],
     "c.toml: [modules.travel] is not a module of the agent mba"),
])
def test_agent_options_of_the_hardware_commands(tmp_path, capsys, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    (tmp_path / "c.toml").write_text("[modules.travel]\nneurons = 64\n")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "x.v").exists() and not (tmp_path / "plan").exists()


@pytest.mark.slow
def test_synth_says_whether_a_declared_mba_fits(tmp_path, capsys):
    """A small declared agent (16 neurons a decoder) through yosys: the report names the
    agent and its modules and says it fits."""
    cfg = tmp_path / "small.toml"
    cfg.write_text("[learning]\nneurons = 16\n")
    report = tmp_path / "r.json"
    assert main(["synth", "--top", "coprocessor", "--agent", SEVEN, "--config", str(cfg),
                 "--json", str(report)]) == 0
    said = capsys.readouterr().out
    assert "the coprocessor of 7 decoders for the agent corridor_following" in said
    assert "fits the xc2v2000" in said
    r = json.loads(report.read_text())
    assert r["fits_xc2v2000"] is True and r["agent"] == "corridor_following"
    assert len(r["modules"]) == len(r["decoders"]) == 7
    assert all(d["neurons"] == 16 for d in r["decoders"])


def test_a_failure_inside_the_simulation_is_one_line_and_keeps_the_last_run(tmp_path, capsys):
    """An input that overflows at the first step fails inside the cocotb job: one line
    (the job's own), and the summary of the run before stays as it was."""
    text = open(SEVEN).read().replace(
        'inputs = ["clip(alpha, -alpha_clip, alpha_clip)", "phi"]',
        'inputs = ["1' + "0" * 200 + ' * 1' + "0" * 200 + ' * alpha", "phi"]')
    agent = tmp_path / "big.toml"
    agent.write_text(text)
    out = tmp_path / "run"
    assert main(["run", "--scenario", "two_rooms", "--steps", "3", "--out", str(out)]) == 0
    before = (out / "summary.json").read_bytes()
    capsys.readouterr()
    assert main(["run", "--scenario", "two_rooms", "--agent", str(agent), "--backend",
                 "icarus", "--steps", "3", "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("mba: error: ") and \
        "module goal_seeking: inputs[0] = " in err[-1] and "too large" in err[-1], err[-1]
    assert (out / "summary.json").read_bytes() == before
