"""Agent declaration files (firmware/declaration.py, firmware/vocabulary.py): the paper's
MBA as a file, what a file may say, and one error line for every mistake."""

import json
import pickle

import numpy as np
import pytest

from firmware import (Agent, AgentConfig, Moment, Sensation, load_checkpoint, restore,
                      save_checkpoint)
from firmware.declaration import load_declaration, paper_declaration, parse_declaration
from firmware.modules import MBA
from hdl.contract.errors import MbaError
from hdl.contract.model import ArmDecoderModel
from sim.cli import main
from sim.loop import agent_shapes
from tests.support.terminal import terminal_lines

import paper_five_python as reference

SENSES = AgentConfig().senses


def random_sensations(n, seed=0):
    """Sensations over the whole input space, with ties and the thresholds hit often."""
    rng = np.random.default_rng(seed)
    marks = np.array([60.0, 100.0, 150.0, 250.0, 300.0, 660.0])
    out = []
    for _ in range(n):
        r = rng.uniform(20, 660, 8)
        r[rng.random(8) < 0.2] = rng.choice(marks)             # thresholds and no echo
        if rng.random() < 0.2:
            r[rng.integers(5)] = r[rng.integers(5)]             # a tie in the front
        out.append(Sensation(tuple(float(x) for x in r), float(rng.uniform(-180, 180)),
                             float(rng.choice([rng.uniform(0, 1200), 150.0])),
                             float(rng.choice([rng.uniform(-40, 40), 0.0, 40.0]))))
    return out


def test_the_file_computes_what_the_python_five_did():
    """Every input, expected value, oracle and reward of the five declared modules equals
    the Python-coded five of session 6, value for value (their floats too)."""
    ss = random_sensations(3000)
    ys = np.random.default_rng(1).choice([-1.0, 0.0, 1.0], len(ss))
    assert [m.name for m in MBA] == list(reference.PAPER_FIVE)
    for m in MBA:
        inputs, reward, judges, ranges, oracle, expected = reference.PAPER_FIVE[m.name]
        assert (m.judges, m.ranges, m.children) == (judges, ranges,
                                                    reference.CHILDREN.get(m.name, ()))
        for k, s in enumerate(ss):
            assert tuple(m.inputs(s, SENSES)) == tuple(inputs(s, SENSES)), (m.name, s)
            assert m.expected(s, SENSES) == expected(s, SENSES)
            assert m.oracle(s, SENSES) == oracle(s, SENSES)
            before = Moment(ss[k - 1], ys[k - 1])
            after = Moment(s, ys[k] if judges == "choice" else None)
            assert m.reward(before, after, SENSES) == reward(before, after, SENSES)
            if judges == "choice":
                assert m.reward(None, after, SENSES) == reward(None, after, SENSES)


TWO_ROOMS_SHA256 = "58d4e4a1e0762a42ed3632a39a40ba5eae8b36da8a00d5a9617e8d2941674c84"


@pytest.mark.parametrize("agent", [None, pytest.param("mba", marks=pytest.mark.slow),
                                   pytest.param("firmware/agents/mba.toml",
                                                marks=pytest.mark.slow)])
def test_the_two_room_run_from_the_file_has_the_digest_of_before(tmp_path, agent):
    """``make run``'s job on the model: 30 episodes of two_rooms (seed 1), then the run;
    the digest of sessions 5-6 (docs/results.md), from the built-in file or named."""
    ck = tmp_path / "tr.npz"
    extra = [] if agent is None else ["--agent", agent]
    assert main(["train", "--scenario", "two_rooms", "--episodes", "30", "--seed", "1",
                 "--out", str(ck), "--quiet", *extra]) == 0
    assert main(["run", "--scenario", "two_rooms", "--checkpoint", str(ck), "--out",
                 str(tmp_path / "run"), *extra]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["decoder_trace_sha256"] == TWO_ROOMS_SHA256


def test_canonical_form_digest_and_pickle():
    d = paper_declaration()
    again = parse_declaration(open(d.source).read().replace("Sec. IV-A", "Section IV-A")
                              .replace('name = "mba"', 'name = "renamed"'), "x.toml")
    assert again == d and again.digest == d.digest          # docs and names do not count
    assert again.name == "renamed"
    back = pickle.loads(pickle.dumps(d))
    assert back == d and back.to_dict() == d.to_dict()
    assert [m.name for m in back.modules] == [m.name for m in d.modules]
    other = parse_declaration(open(d.source).read().replace(
        '"sign(rho1 - SD)"', '"sign(rho2 - SD)"'), "y.toml")
    assert other != d and d.difference(other) == "module cruise differs in its expected"


def test_checkpoints_record_the_declaration(tmp_path):
    seven = load_declaration("examples/corridor_following.toml")
    agent = Agent([ArmDecoderModel(p) for p in agent_shapes(None, seven)], None, seven)
    assert agent.root == "safety_ensurance" and len(agent.templates) == 7
    save_checkpoint(tmp_path / "seven.npz", agent)
    ck = load_checkpoint(tmp_path / "seven.npz")
    assert ck.declaration == seven and ck.names == [m.name for m in seven.modules]
    # the paper's agent refuses it, in one line naming both
    five = Agent([ArmDecoderModel(p) for p in agent_shapes()], None)
    with pytest.raises(MbaError, match=r"trained with the agent declaration "
                       r"'corridor_following' \(.*\), not with this agent's 'mba'"):
        restore(five, ck)


def test_a_checkpoint_of_before_declarations_is_the_papers(tmp_path):
    """Checkpoints written before declarations were recorded (no ``agent`` in meta) hold
    the paper's five."""
    import zipfile
    five = Agent([ArmDecoderModel(p) for p in agent_shapes()], None)
    save_checkpoint(tmp_path / "new.npz", five)
    with zipfile.ZipFile(tmp_path / "new.npz") as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    meta = np.load(tmp_path / "new.npz")["meta"][()]
    old = json.loads(str(meta))
    del old["agent"]
    import io
    buf = io.BytesIO()
    np.save(buf, np.array(json.dumps(old)))
    members["meta.npy"] = buf.getvalue()
    with zipfile.ZipFile(tmp_path / "old.npz", "w") as zf:
        for n, b in members.items():
            zf.writestr(n, b)
    assert load_checkpoint(tmp_path / "old.npz").declaration == paper_declaration()


def test_module_learning_keys_sit_between_learning_and_the_configuration():
    text = open("examples/corridor_following.toml").read().replace(
        'name = "corridor_following"\nkind = "primitive"',
        'name = "corridor_following"\nkind = "primitive"\nlearning = { neurons = 32, t_min = 0.1 }')
    d = parse_declaration(text, "x.toml")
    k = [m.name for m in d.modules].index("corridor_following")
    assert agent_shapes(None, d)[k].neurons == 32 and agent_shapes(None, d)[0].neurons == 128
    cfg = AgentConfig().with_learning(neurons=64)
    assert [p.neurons for p in agent_shapes(cfg, d)] == [64, 64, 64, 64, 32, 64, 64]
    cfg = cfg.with_module("corridor_following", neurons=16)
    assert agent_shapes(cfg, d)[k].neurons == 16
    assert cfg.module_of(d.modules[k], k).arm.t_min == 0.1


# ------------------------------------------------------------------ one error a mistake
BASE = open("firmware/agents/mba.toml").read()


def edit(old, new, text=BASE):
    assert old in text, old
    return text.replace(old, new, 1)


GS = 'name = "goal_seeking"\nkind = "primitive"'
CRUISE = 'name = "cruise"\nkind = "composition"'
BAD = [
    # (file text, what the one error line says: the module and the field)
    (edit('inputs = ["clip(alpha, -alpha_clip, alpha_clip)", "phi"]', 'inputs = ["alpah", "phi"]'),
     "module goal_seeking: inputs[0]: unknown input 'alpah'; allowed: A, B, C"),
    (edit('children = ["goal_seeking", "cruise"]', 'children = ["goal_seeking", "crusie"]'),
     "composition safety_ensurance: child 'crusie' is not declared"),
    (edit('children = ["obstacle_avoiding", "vacancy_pursuing"]',
          'children = ["obstacle_avoiding", "safety_ensurance"]'),
     "module cruise: children: compositions form a cycle (cruise -> safety_ensurance -> "
     "cruise, each a child of the next)"),
    (edit("ranges = [[-90, 90], [-40, 40]]", "ranges = [[-90, 90], [40, 40]]"),
     "module goal_seeking: ranges[1] = [40, 40] is empty; allowed: low < high"),
    (edit("ranges = [[-90, 90], [-40, 40]]", "ranges = [[-90, 90]]"),
     "module goal_seeking: ranges has 1 pairs for 2 inputs"),
    (edit("ranges = [[-90, 90], [-40, 40]]", "ranges = [[-90, 90], [-40, 40000]]"),
     "module goal_seeking: ranges[1] = [-40, 40000] is out of range"),
    (edit(GS, GS + '\ncolour = "red"'), "unknown key 'colour' in module goal_seeking"),
    (edit(GS, 'name = "goal_seeking"\nkind = "primative"'),
     "module goal_seeking: kind = 'primative' is not allowed; allowed: primitive, composition"),
    (edit('reward = { rule = "change", quantity = "alpha + phi" }',
          'reward = { rule = "better" }'),
     "module goal_seeking: reward.rule = 'better' is not allowed; allowed: change, "
     "expected_output"),
    (edit('reward = { rule = "change", quantity = "alpha + phi" }', 'reward = { rule = "change" }'),
     "missing key 'quantity' in module goal_seeking: reward"),
    (edit('reward = { rule = "change", quantity = "alpha + phi" }',
          'reward = { rule = "change", quantity = "alpha + phi", sharpness = 2 }'),
     "unknown key 'sharpness' in module goal_seeking: reward; allowed: rule, quantity, "
     "tolerance"),
    (edit('expected = "sign(rho1 - SD)"', ""),
     "module cruise: reward.rule = 'expected_output' needs the module's expected value"),
    (edit('reward = { rule = "change", quantity = "alpha + phi" }',
          'reward = { rule = "change", quantity = "alpha / phi" }'),
     "module goal_seeking: reward.quantity = 'alpha / phi': '/' is not allowed"),
    (edit('expected = "clip(-alpha, -40, 40)"', 'expected = "clamp(-alpha, -40, 40)"'),
     "module goal_seeking: expected = 'clamp(-alpha, -40, 40)': unknown function 'clamp'"),
    (edit('expected = "clip(-alpha, -40, 40)"', 'expected = "clip(-alpha, 40)"'),
     "module goal_seeking: expected = 'clip(-alpha, 40)': clip takes 3 arguments, not 2"),
    (edit('expected = "clip(-alpha, -40, 40)"', 'expected = "phi.__class__"'),
     "module goal_seeking: expected = 'phi.__class__': an attribute is not allowed"),
    (edit('expected = "clip(-alpha, -40, 40)"', 'expected = "__import__(\'os\')"'),
     "module goal_seeking: expected = \"__import__('os')\": unknown function '__import__'"),
    (edit('expected = "clip(-alpha, -40, 40)"', 'expected = "alpha +"'),
     "module goal_seeking: expected = 'alpha +' is not an expression"),
    (edit('expected = "clip(-alpha, -40, 40)"', '#').replace(
        'inputs = ["clip(alpha, -alpha_clip, alpha_clip)", "phi"]', 'inputs = ["expected", "phi"]'),
     "module goal_seeking: inputs[0]: unknown input 'expected'; this module declares no "
     "expected value"),
    (edit('reward = { rule = "change", quantity = "alpha + phi" }',
          'reward = { rule = "change", quantity = "alpha + phi", tolerance = "phi" }'),
     "module goal_seeking: reward.tolerance: unknown input 'phi'; allowed: rho1, rho2"),
    (edit("angles = [-40, -20, 0, 20, 40]", "angles = [-40, -20, 0, 20]"),
     "module vacancy_pursuing: expected.angles = [-40, -20, 0, 20] is not allowed; allowed: "
     "five entries"),
    (edit('select = "longest"', 'select = "farthest"'),
     "module vacancy_pursuing: expected.select = 'farthest' is not allowed"),
    (edit(CRUISE, CRUISE + '\nmixer = "softmax"'),
     "module cruise: mixer = 'softmax' is not allowed; allowed: pair"),
    (edit('children = ["obstacle_avoiding", "vacancy_pursuing"]',
          'children = ["obstacle_avoiding"]'),
     "module cruise: children = ['obstacle_avoiding'] is not allowed; allowed: a list of 2 "
     "module names (mixer pair)"),
    (edit(GS, GS + '\nchildren = ["cruise", "obstacle_avoiding"]'),
     "unknown key 'children' in module goal_seeking; allowed: name, kind, doc, inputs"),
    (edit('name = "vacancy_pursuing"', 'name = "obstacle_avoiding"'),
     "module obstacle_avoiding is declared twice"),
    (edit('root = "safety_ensurance"', 'root = "cruise"'),
     "[agent] root = 'cruise' is a child of a composition"),
    (edit('root = "safety_ensurance"', 'root = "drive"'),
     "[agent] root = 'drive' is not a declared module"),
    (edit(GS, GS + "\nlearning = { neurons = 100000 }"),
     "module goal_seeking: learning: neurons must be between 2 and 1024, not 100000"),
    (edit(GS, GS + "\nlearning = { betta = 0.1 }"),
     "unknown key 'betta' in module goal_seeking: learning"),
    (edit(GS, GS + "\nlearning = { beta = 2.0 }"),
     "module goal_seeking: learning.beta = 2.0 is not allowed; allowed: a number > 0 and <= 1"),
    (edit('[agent]', '[agnet]'),
     "unknown key 'agnet' at the top level; allowed: [agent], [[module]]"),
    (edit('name = "goal_seeking"', 'name = "goal seeking"'),
     "module 1: name = 'goal seeking' is not allowed; allowed: an identifier"),
    ("[agent]\nname = 'empty'\n", "missing key 'module' at the top level; required: module"),
    (edit('expected = "clip(-alpha, -40, 40)"', 'expected = "' + "-" * 600 + 'alpha"'),
     "module goal_seeking: expected = '------"),
    (edit('expected = "clip(-alpha, -40, 40)"', 'expected = "' + "alpha and " * 400 + 'phi"'),
     "characters long; allowed: at most 2000"),
    (edit("ranges = [[-90, 90], [-40, 40]]", "ranges = [[-90, 90], [0, 1]]"),
     "module goal_seeking: ranges[1] = [0, 1]: normaliser range 0:1 is too narrow"),
    (edit('children = ["obstacle_avoiding", "vacancy_pursuing"]',
          'children = ["obstacle_avoiding", "obstacle_avoiding"]'),
     "module cruise: children = ['obstacle_avoiding', 'obstacle_avoiding'] is not allowed; "
     "allowed: 2 different modules"),
    (BASE + "".join(f'\n[[module]]\nname = "extra{k}"\nkind = "primitive"\ninputs = ["phi"]\n'
                    f'ranges = [[-40, 40]]\nreward = {{ rule = "change", quantity = "phi" }}\n'
                    for k in range(11)), "module has 16 items; allowed: 1 to 15 [[module]] tables"),
    (edit(GS, GS + "\nlearning = { ranges = [[0, 1]] }"),
     "unknown key 'ranges' in module goal_seeking: learning"),
    (edit("[agent]", "[agent"), "not valid TOML"),
]


@pytest.mark.parametrize("text,message", BAD, ids=[m[:50] for _, m in BAD])
def test_every_declaration_error_is_one_line_naming_module_and_field(tmp_path, capsys, text,
                                                                     message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "run"
    assert main(["run", "--scenario", "two_rooms", "--agent", str(path), "--steps", "5",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"mba: error: {path}: "), err
    assert message in err[0], err[0]
    assert not out.exists()                       # nothing written


def test_a_missing_or_unknown_agent_is_one_error(tmp_path, capsys):
    for spec, message in ((str(tmp_path / "none.toml"), "no such agent declaration file"),
                          ("seven", "agent 'seven' is not allowed; allowed: a built-in "
                                    "declaration (mba) or a declaration file (.toml)"),
                          (str(tmp_path), "cannot read the agent declaration")):
        assert main(["train", "--scenario", "two_rooms", "--episodes", "1", "--agent", spec,
                     "--out", str(tmp_path / "x.npz")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "x.npz").exists()


def test_a_configuration_of_other_modules_is_refused(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[modules.corridor_following]\nneurons = 64\n")
    ck = tmp_path / "x.npz"
    assert main(["train", "--scenario", "two_rooms", "--episodes", "1", "--config", str(cfg),
                 "--out", str(ck), "--quiet"]) == 2
    assert "[modules.corridor_following] is not a module of this agent" in \
        capsys.readouterr().err
    assert main(["train", "--scenario", "two_rooms", "--episodes", "1", "--config", str(cfg),
                 "--agent", "examples/corridor_following.toml", "--out", str(ck),
                 "--quiet"]) == 0
    assert load_checkpoint(ck).config.modules["corridor_following"]["neurons"] == 64


def test_a_run_that_overflows_is_one_line(tmp_path, capsys):
    """Integer constants are bounded, their products are not: an input that leaves the
    floats stops the run with one line naming the module and the field."""
    path = tmp_path / "big.toml"
    path.write_text(edit('inputs = ["clip(alpha, -alpha_clip, alpha_clip)", "phi"]',
                         'inputs = ["1' + "0" * 200 + ' * 1' + "0" * 200 + ' * alpha", "phi"]'))
    assert main(["run", "--scenario", "two_rooms", "--agent", str(path), "--steps", "3",
                 "--out", str(tmp_path / "run")]) == 2
    err = terminal_lines(capsys.readouterr().err)
    assert len(err) == 1 and err[0].startswith("mba: error: ") and \
        "module goal_seeking: inputs[0] = " in err[0] and \
        "gives a number too large for a float" in err[0], err


def test_a_task_the_agent_cannot_run_is_one_line(tmp_path, capsys):
    """open_place's task runs goal seeking alone: an agent without it says so."""
    path = tmp_path / "no_gs.toml"
    text = BASE.replace('children = ["goal_seeking", "cruise"]',
                        'children = ["vacancy_pursuing", "cruise"]')
    text = text.replace('children = ["obstacle_avoiding", "vacancy_pursuing"]',
                        'children = ["obstacle_avoiding", "oa2"]')
    text = text.replace('name = "goal_seeking"', 'name = "oa2"')
    path.write_text(text)
    assert main(["run", "--scenario", "open_place", "--agent", str(path), "--steps", "3",
                 "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["mba: error: the scenario's task 'goal_seeking' runs module 'goal_seeking' "
                   "alone, which this agent does not have; its modules: oa2, "
                   "obstacle_avoiding, vacancy_pursuing, cruise, safety_ensurance"], err


def test_the_module_limit_is_the_coprocessors():
    from firmware.declaration import MAX_MODULES
    from hdl.rtl.coprocessor import MAX_DECODERS
    assert MAX_MODULES == MAX_DECODERS
