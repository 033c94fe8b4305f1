"""Pictures (PNG, SVG, GIF; the CLI writes them atomically) and the two subcommands."""

import json
import os
import subprocess
import sys

import pytest

from hdl.contract.errors import MbaError
from hdl.contract.fileio import atomic_write_bytes
from sim import cli as mba_cli
from sim.reference import ReferencePolicy
from sim.world import World, WorldError, builtin_names, load_scenario
from sim.world.plot import animate_run, figure_bytes, plot_run


@pytest.fixture(scope="module")
def driven_world():
    world = World.from_scenario("simple_workspace", seed=0)
    policy = ReferencePolicy(world.scenario.task)
    info = world.observe()
    while not info.done:
        info = world.step(policy(info))
    return world


def no_temp_files(folder):
    return not [p for p in os.listdir(folder) if p.endswith(".tmp")]


def test_png_and_svg_of_a_run(driven_world):
    fig = plot_run(world=driven_world)
    assert figure_bytes(fig, "png")[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in figure_bytes(fig, "svg")


def test_scenario_only_and_bad_format():
    fig = plot_run("two_rooms")
    assert len(figure_bytes(fig, "png")) > 1000
    with pytest.raises(WorldError, match="allowed: png, svg"):
        figure_bytes(fig, "jpg")
    with pytest.raises(WorldError, match="needs a scenario or a world"):
        plot_run()


def test_gif_animation(tmp_path, driven_world):
    from PIL import Image

    gif, n = animate_run(driven_world, max_frames=40)
    assert 2 <= n <= 41
    out = tmp_path / "run.gif"
    out.write_bytes(gif)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == n
    with pytest.raises(WorldError, match="needs a world or a scenario and a trajectory"):
        animate_run(scenario="two_rooms")


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "new" / "f.bin"   # parents are created
    atomic_write_bytes(target, b"old")

    def boom(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(MbaError, match="No space left on device"):
        atomic_write_bytes(target, b"partial")
    assert target.read_bytes() == b"old"
    assert no_temp_files(target.parent)
    monkeypatch.undo()
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new"


def sim_main(argv, monkeypatch):
    return mba_cli.main(argv)


def test_cli_scenarios_lists_builtins(capsys, monkeypatch):
    assert sim_main(["scenarios"], monkeypatch) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == builtin_names()
    for ln in lines:
        name = ln.split()[0]
        assert ln[len(name):].strip() == load_scenario(name).description


def test_cli_world_draws(tmp_path, capsys, monkeypatch):
    out = tmp_path / "w.svg"
    assert sim_main(["world", "--scenario", "corridor", "--out", str(out)], monkeypatch) == 0
    assert "<svg" in out.read_text()
    out = tmp_path / "w.png"
    gif = tmp_path / "w.gif"
    metrics = tmp_path / "w.json"
    rc = sim_main(["world", "--scenario", "open_place", "--out", str(out), "--drive",
                   "--gif", str(gif), "--metrics", str(metrics)], monkeypatch)
    assert rc == 0
    printed = capsys.readouterr().out
    assert "reached_goal=True" in printed
    assert json.loads(metrics.read_text())["reached_goal"] is True
    assert gif.read_bytes()[:4] == b"GIF8" and out.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv,words", [
    (["--out", "x.jpg"], "allowed: a file name ending in .png or .svg"),
    (["--out", "x.png", "--gif", "x.gif"], "need --drive"),
    (["--out", "x.png", "--drive", "--gif", "x.mp4"], "allowed: a file name ending in .gif"),
    (["--out", "x.png", "--drive", "--max-steps", "0"], "allowed: >= 1"),
])
def test_cli_world_user_errors(tmp_path, capsys, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    rc = sim_main(["world", "--scenario", "open_place"] + argv, monkeypatch)
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and words in err and "Traceback" not in err


def test_importing_the_world_and_the_cli_loads_no_matplotlib():
    # The layers themselves are checked by import-linter (pyproject.toml).
    code = ("import sys, sim.world, sim.cli, sim.world.gym_env, sim.reference; "
            "assert 'matplotlib' not in sys.modules, 'matplotlib imported eagerly'")
    subprocess.run([sys.executable, "-c", code], check=True)
