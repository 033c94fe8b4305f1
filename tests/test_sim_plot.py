"""Pictures (PNG, SVG, GIF, written atomically) and the two subcommands."""

import json
import os
import subprocess
import sys

import pytest

from mba import cli as mba_cli
from mba.errors import MbaError
from mba.sim import ReferencePolicy, World, builtin_names, load_scenario
from mba.sim.plot import animate_run, atomic_write, plot_run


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


def test_png_and_svg_of_a_run(tmp_path, driven_world):
    png = tmp_path / "run.png"
    svg = tmp_path / "run.svg"
    plot_run(world=driven_world, out=png)
    plot_run(world=driven_world, out=svg)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = svg.read_text()
    assert "<svg" in text
    assert no_temp_files(tmp_path)


def test_scenario_only_and_bad_suffix(tmp_path):
    plot_run("two_rooms", out=tmp_path / "d.png")
    assert (tmp_path / "d.png").stat().st_size > 1000
    with pytest.raises(MbaError, match="allowed: .png, .svg"):
        plot_run("two_rooms", out=tmp_path / "d.jpg")
    plot_run("two_rooms", out=tmp_path / "new" / "d.svg")  # parents are created
    assert "<svg" in (tmp_path / "new" / "d.svg").read_text()


def test_gif_animation(tmp_path, driven_world):
    from PIL import Image

    out = tmp_path / "run.gif"
    n = animate_run(out, driven_world, max_frames=40)
    assert 2 <= n <= 41
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == n
    with pytest.raises(MbaError, match="allowed: .gif"):
        animate_run(tmp_path / "run.mp4", driven_world)
    assert no_temp_files(tmp_path)


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    target = tmp_path / "f.bin"
    target.write_bytes(b"old")

    def boom(f):
        f.write(b"partial")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(target, boom)
    assert target.read_bytes() == b"old"
    assert no_temp_files(tmp_path)
    atomic_write(target, lambda f: f.write(b"new"))
    assert target.read_bytes() == b"new"


def sim_main(argv, monkeypatch):
    monkeypatch.setattr(mba_cli, "COMMAND_MODULES", ["mba.sim.cli"])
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


def test_importing_mba_sim_keeps_the_boundaries():
    code = ("import sys, mba.sim, mba.sim.cli, mba.sim.gym_env, mba.sim.reference; "
            "bad = [m for m in sys.modules if m.split('.')[:2] in "
            "(['mba', 'firmware'], ['mba', 'hdl'], ['mba', 'decoder'])]; "
            "assert not bad, bad; "
            "assert 'matplotlib' not in sys.modules, 'matplotlib imported eagerly'")
    subprocess.run([sys.executable, "-c", code], check=True)
