"""``mba schema``: the JSON Schemas of the four file formats, committed as printed, that
every shipped file meets (``jsonschema``, ``taplo``) and that refuse what the loaders
refuse where a schema can say it; and every shipped file loads as before pydantic."""

import glob
import json
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import jsonschema
import pytest

from sim.cli import main
from sim.schema_cli import FORMATS

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "sim"))
from loaded_files import snapshot  # noqa: E402
from test_world_scenario import BAD as SCENARIO_BAD, GOOD as SCENARIO_GOOD  # noqa: E402

#: Every shipped file and its format (the #:schema line names the schema).
SHIPPED = sorted(glob.glob(str(ROOT / "configs/*.toml")) + glob.glob(str(ROOT / "examples/*.toml"))
                 + glob.glob(str(ROOT / "firmware/agents/*.toml"))
                 + glob.glob(str(ROOT / "sim/world/scenarios/*.toml"))
                 + glob.glob(str(ROOT / "sweeps/*.toml")))
#: The scenario mistakes that need the geometry or the TOML parser, not a schema.
GEOMETRY = {"goal outside", "goal negative", "goal in a box", "start in a box",
            "start in a wall", "start outside", "wall repeated point", "toml syntax"}


def printed(fmt, capsys):
    assert main(["schema", fmt]) == 0
    return capsys.readouterr().out


def kind_of(path):
    first = Path(path).read_text().splitlines()[0]
    assert first.startswith("#:schema "), path
    target = (Path(path).parent / first.split(" ", 1)[1]).resolve()
    assert target.parent == ROOT / "docs" / "schemas", first
    return target.name.split(".")[0]


@pytest.mark.parametrize("fmt", FORMATS)
def test_the_committed_schema_is_what_mba_schema_prints(fmt, capsys):
    text = printed(fmt, capsys)
    assert (ROOT / "docs" / "schemas" / f"{fmt}.schema.json").read_text() == text, \
        f"regenerate: mba schema {fmt} > docs/schemas/{fmt}.schema.json"
    jsonschema.Draft202012Validator.check_schema(json.loads(text))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(Path(p).relative_to(ROOT)))
def test_every_shipped_file_names_and_meets_its_schema(path, capsys):
    schema = json.loads(printed(kind_of(path), capsys))
    jsonschema.validate(tomllib.loads(Path(path).read_text()), schema)


def test_every_shipped_file_loads_as_before():
    before = json.loads((ROOT / "tests" / "data" / "loaded_before.json").read_text())
    assert snapshot() == before


@pytest.mark.parametrize("case", [c for c in SCENARIO_BAD if c[0] not in GEOMETRY],
                         ids=lambda c: c[0])
def test_the_scenario_schema_refuses_the_bad_scenarios(case, capsys):
    _, old, new, _ = case
    schema = json.loads(printed("scenario", capsys))
    jsonschema.validate(tomllib.loads(SCENARIO_GOOD), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(tomllib.loads(SCENARIO_GOOD.replace(old, new, 1)), schema)


@pytest.mark.parametrize("fmt,text", [
    ("config", "[learning]\nbeta = 0\n"),
    ("config", "[modules.cruise]\nwings = 2\n"),
    ("agent", open(ROOT / "firmware/agents/mba.toml").read().replace(
        'kind = "primitive"', 'kind = "primative"', 1)),
    ("sweep", "[sweep]\nbackends = [\"spice\"]\n[[scenario]]\nname = \"open_place\"\n"
              "episodes = 1\n"),
    ("sweep", "[[scenario]]\nname = \"moon\"\nepisodes = 1\n"),
])
def test_the_other_schemas_refuse_what_their_loaders_refuse(fmt, text, capsys):
    schema = json.loads(printed(fmt, capsys))
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(tomllib.loads(text), schema)


def taplo(*args):
    exe = shutil.which("taplo", path=str(Path(sys.executable).parent)) or "taplo"
    return subprocess.run([exe, "check", "--no-auto-config", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT)


def test_taplo_checks_every_shipped_file_by_its_schema_line():
    res = taplo(*SHIPPED)
    assert res.returncode == 0, res.stderr[-2000:]


def test_taplo_refuses_a_bad_scenario_with_the_schemas_complaint(tmp_path):
    bad = tmp_path / "bad.toml"
    schema = ROOT / "docs" / "schemas" / "scenario.schema.json"
    text = (ROOT / "sim/world/scenarios/two_rooms.toml").read_text().split("\n", 1)[1]
    bad.write_text(f"#:schema {schema}\n" + text.replace('task = "safety_ensurance"',
                                                          'task = "dancing"'))
    res = taplo(bad)
    assert res.returncode != 0
    assert '"dancing" is not one of ["goal_seeking","cruise","safety_ensurance"]' in res.stderr
