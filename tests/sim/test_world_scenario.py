"""Scenario files: the built-ins, round trips, and one clear error per bad file."""

import argparse

import pytest

from sim import cli as mba_cli
from sim.world.errors import WorldError
from sim.world import (BUILTIN_SCENARIOS, Scenario, builtin_names, load_scenario,
                     parse_scenario)
from sim.world.geometry import point_in_polygon

GOOD = """\
name = "demo"
description = "a demo"

[world]
size = [1200, 1200]
walls = [[[0, 600], [500, 600]]]
boxes = [{ center = [300, 350], size = [120, 80], angle = 0 }]

[robot]
start = [400, 50]
heading = 90

[goal]
position = [500, 800]
radius = 40

[run]
task = "safety_ensurance"
max_steps = 3000
"""


def test_the_issue_example_parses():
    sc = parse_scenario(GOOD, source="demo.toml")
    assert sc.name == "demo" and sc.size == (1200.0, 1200.0)
    assert sc.walls[0].points == ((0.0, 600.0), (500.0, 600.0)) and sc.walls[0].thickness == 10
    assert sc.boxes[0].center == (300.0, 350.0) and sc.boxes[0].size == (120.0, 80.0)
    assert sc.start == (400.0, 50.0) and sc.heading == 90.0
    assert sc.goal == (500.0, 800.0) and sc.goal_radius == 40.0
    assert sc.task == "safety_ensurance" and sc.max_steps == 3000
    assert sc.bump_mode == "backward" and sc.noise_sigma == 0.0


def test_optional_keys():
    text = GOOD.replace("walls = [[[0, 600], [500, 600]]]",
                        "wall_thickness = 20\nwalls = [[[0, 600], [500, 600]], "
                        "{ points = [[700, 0], [700, 300]], thickness = 30 }]")
    text += 'bump_mode = "rewind"\n[sensors]\nnoise_sigma = 2.5\ndropout = 0.01\n'
    text = text.replace("heading = 90", "heading = 90\nphi = -10")
    sc = parse_scenario(text)
    assert [w.thickness for w in sc.walls] == [20.0, 30.0]
    assert sc.bump_mode == "rewind" and sc.noise_sigma == 2.5 and sc.dropout == 0.01
    assert sc.phi == -10.0


def test_builtins_are_the_papers_four_experiments():
    names = builtin_names()
    assert names[:4] == list(BUILTIN_SCENARIOS)
    # the scenarios before session 5 stay, under other names, after the four
    assert set(names[4:]) == {"corridor_side_boxes", "simple_workspace_offset"}
    a, b, c, d = (load_scenario(n) for n in BUILTIN_SCENARIOS)
    assert (a.task, a.start, a.goal) == ("goal_seeking", (700.0, 100.0), (300.0, 600.0))
    assert not a.walls and not a.boxes
    assert b.task == "cruise" and len(b.boxes) >= 2
    assert (c.task, c.start, c.goal) == ("safety_ensurance", (400.0, 50.0), (500.0, 800.0))
    assert len(c.boxes) == 1 and not c.walls
    assert (d.task, d.start, d.goal) == ("safety_ensurance", (500.0, 100.0), (600.0, 1100.0))
    for sc in (a, b, c, d):
        assert sc.source == f"builtin:{sc.name}" and sc.description


def blocked(sc, point):
    return any(point_in_polygon(point, poly) for _, poly in sc.obstacle_polygons())


def test_two_rooms_geometry_matches_the_paper():
    d = load_scenario("two_rooms")
    # lower room: a wall above the start, its exit at the bottom of its right wall
    assert blocked(d, (500, 450)) and blocked(d, (1000, 400))
    assert not blocked(d, (1000, 150))
    # upper room: the goal inside it, closed on the right and top-right, open top-left
    assert blocked(d, (1000, 1000)) and blocked(d, (700, 1300))
    assert not blocked(d, (200, 1300))
    # nothing narrower than the ~240 cm turning circle: the corridor and the passage
    assert d.size[0] - 1000 >= 240 and d.size[1] - 1300 >= 240


def test_round_trip_through_toml():
    for name in builtin_names():
        sc = load_scenario(name)
        again = parse_scenario(sc.to_toml(), source="again")
        assert again == sc


def test_file_and_passthrough(tmp_path):
    f = tmp_path / "demo.toml"
    f.write_text(GOOD)
    sc = load_scenario(f)
    assert isinstance(sc, Scenario) and sc.source == str(f)
    assert load_scenario(sc) is sc


BAD = [
    # (what, replace this, by that, words the message must contain)
    ("unknown top key", 'name = "demo"', 'name = "demo"\ncolour = "red"',
     ["unknown key 'colour' at the top level", "allowed: name, description"]),
    ("unknown world key", "size = [1200, 1200]", "size = [1200, 1200]\nfloor = 1",
     ["unknown key 'floor'", "[world]", "allowed: size, walls, boxes"]),
    ("unknown box key", "angle = 0 }", "angle = 0, colour = 1 }",
     ["unknown key 'colour'", "boxes[0]", "allowed: center, size, angle"]),
    ("unknown wall key", "walls = [[[0, 600], [500, 600]]]",
     "walls = [{ points = [[0, 600], [500, 600]], width = 3 }]",
     ["unknown key 'width'", "walls[0]", "allowed: points, thickness"]),
    ("unknown task", 'task = "safety_ensurance"', 'task = "dancing"',
     ["[run] task", "'dancing'", "allowed: goal_seeking, cruise, safety_ensurance"]),
    ("unknown bump mode", "max_steps = 3000", 'max_steps = 3000\nbump_mode = "teleport"',
     ["[run] bump_mode", "allowed: backward, rewind, none"]),
    ("goal outside", "position = [500, 800]", "position = [1500, 800]",
     ["[goal] position", "outside the world", "allowed: 0 < x < 1200"]),
    ("goal negative", "position = [500, 800]", "position = [500, -5]",
     ["[goal] position", "outside the world"]),
    ("goal in a box", "position = [500, 800]", "position = [300, 350]",
     ["[goal] position", "inside the obstacle", "boxes[0]", "allowed"]),
    ("start in a box", "start = [400, 50]", "start = [250, 330]",
     ["[robot] start", "inside the obstacle", "boxes[0]", "allowed"]),
    ("start in a wall", "start = [400, 50]\nheading = 90", "start = [100, 560]\nheading = 90",
     ["[robot] start", "walls[0]", "allowed"]),
    ("start outside", "start = [400, 50]", "start = [400, 5]",
     ["[robot] start", "outside", "allowed: the whole body inside"]),
    ("size type", "size = [1200, 1200]", 'size = "big"',
     ["[world] size", "allowed: [width, height]", "'big'"]),
    ("size negative", "size = [1200, 1200]", "size = [1200, -3]",
     ["[world] size", "width > 0 and height > 0"]),
    ("point type", "start = [400, 50]", 'start = [400, "a"]',
     ["[robot] start", "allowed: [x, y]"]),
    ("point length", "start = [400, 50]", "start = [400, 50, 3]",
     ["[robot] start", "allowed: [x, y]"]),
    ("heading type", "heading = 90", 'heading = "north"',
     ["[robot] heading", "allowed: a number (degrees)"]),
    ("bool is not a number", "radius = 40", "radius = true",
     ["[goal] radius", "allowed: a number", "true"]),
    ("radius zero", "radius = 40", "radius = 0",
     ["[goal] radius", "allowed: a number > 0"]),
    ("max_steps float", "max_steps = 3000", "max_steps = 30.5",
     ["[run] max_steps", "integer"]),
    ("max_steps zero", "max_steps = 3000", "max_steps = 0",
     ["[run] max_steps", "allowed: an integer >= 1"]),
    ("name type", 'name = "demo"', "name = 3", ["name = 3", "allowed: a non-empty string"]),
    ("section type", 'name = "demo"', 'sensors = 5\nname = "demo"',
     ["sensors = 5", "allowed: a table [sensors]"]),
    ("missing section", "[goal]\nposition = [500, 800]\nradius = 40\n", "",
     ["missing", "'goal'", "required"]),
    ("missing key", "radius = 40\n", "", ["[goal]", "missing key 'radius'", "required"]),
    ("wall one point", "walls = [[[0, 600], [500, 600]]]", "walls = [[[0, 600]]]",
     ["walls[0]", "at least two"]),
    ("wall repeated point", "walls = [[[0, 600], [500, 600]]]",
     "walls = [[[0, 600], [0, 600]]]", ["walls[0][1]", "repeats"]),
    ("boxes type", "boxes = [{ center = [300, 350], size = [120, 80], angle = 0 }]",
     "boxes = 3", ["[world] boxes", "allowed: a list of tables"]),
    ("box missing size", "size = [120, 80], ", "", ["boxes[0]", "missing key 'size'"]),
    ("box size", "size = [120, 80]", "size = [120, 0]", ["boxes[0].size", "allowed"]),
    ("dropout", "max_steps = 3000", "max_steps = 3000\n[sensors]\ndropout = 1",
     ["[sensors] dropout", "allowed: a number >= 0 and < 1"]),
    ("noise", "max_steps = 3000", "max_steps = 3000\n[sensors]\nnoise_sigma = -1",
     ["[sensors] noise_sigma", "allowed"]),
    ("phi", "heading = 90", "heading = 90\nphi = 50",
     ["[robot] phi", "allowed: a number from -40 to 40"]),
    ("toml syntax", "heading = 90", "heading = = 90", ["not valid TOML", "line"]),
]


@pytest.mark.parametrize("what,old,new,words", BAD, ids=[b[0] for b in BAD])
def test_bad_file_gives_one_clear_line(tmp_path, what, old, new, words):
    assert old in GOOD, what
    f = tmp_path / "bad.toml"
    f.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(WorldError) as exc:
        load_scenario(f)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(f"{f}: "), msg
    for w in words:
        assert w in msg, (w, msg)


def test_missing_file_and_unknown_name(tmp_path):
    with pytest.raises(WorldError) as exc:
        load_scenario(tmp_path / "nope.toml")
    msg = str(exc.value)
    assert "nope.toml" in msg and "not found" in msg and "two_rooms" in msg and "\n" not in msg
    with pytest.raises(WorldError, match="allowed: a path to a .toml file or one of open_place"):
        load_scenario("no_such_builtin")


def test_directory_and_binary_file(tmp_path):
    with pytest.raises(WorldError, match="is a directory"):
        load_scenario(tmp_path)
    f = tmp_path / "bin.toml"
    f.write_bytes(b"\xff\xfe\x00name")
    with pytest.raises(WorldError, match="not a UTF-8 text file"):
        load_scenario(f)


def sim_only_main(argv, monkeypatch):
    return mba_cli.main(argv)


@pytest.mark.parametrize("case", [BAD[4], BAD[6], BAD[9], BAD[-1]], ids=lambda c: c[0])
def test_cli_prints_one_line_and_no_traceback(tmp_path, capsys, monkeypatch, case):
    _, old, new, words = case
    f = tmp_path / "bad.toml"
    f.write_text(GOOD.replace(old, new, 1))
    rc = sim_only_main(["world", "--scenario", str(f), "--out", str(tmp_path / "x.png")],
                       monkeypatch)
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("mba: error: ") and "Traceback" not in err
    assert str(f) in err and words[0] in err
    assert not (tmp_path / "x.png").exists()


def test_register_uses_set_defaults():
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    from sim import cli

    cli.register(sub)
    args = parser.parse_args(["scenarios"])
    assert args.func is cli.cmd_scenarios
    args = parser.parse_args(["world", "--scenario", "two_rooms", "--out", "x.png"])
    assert args.func is cli.cmd_world
