"""The configuration file: defaults, every key settable, one-line errors."""

import subprocess
import sys
from pathlib import Path

import pytest

from sim.cli import main
from hdl.contract.errors import MbaError
from firmware import AgentConfig, load_config, parse_config
from firmware.config import LEARNING_KEYS
from sim.cosim.backends import make_agent

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ROOT / "configs" / "default.toml"


def test_default_file_is_the_built_in_defaults():
    from firmware import MBA
    cfg, ref = load_config(DEFAULT), AgentConfig()
    assert cfg.seed == ref.seed and cfg.senses == ref.senses and cfg.learning == ref.learning
    for k, d in enumerate(MBA):
        assert cfg.module(d.name, d.dims, d.ranges, k) == ref.module(d.name, d.dims, d.ranges, k)
        assert cfg.modules[d.name]["ranges"] == d.ranges      # each module written out


def test_round_trip_through_toml():
    cfg = AgentConfig().with_module("cruise", t_min=0.03, ranges=[[0, 660], [0, 300]])
    again = parse_config(cfg.to_toml(), "again")
    assert again.to_dict() == cfg.to_dict()
    mc = again.module("cruise", 2, ((0, 660), (0, 660)))
    assert mc.ranges == ((0, 660), (0, 300)) and mc.arm.t_min == 0.03


def test_every_key_reaches_the_module():
    text = """
seed = 7
[senses]
rho1 = 120
u_zero = 0
[learning]
beta = 0.2
lambda = 0.3
discount = 0.4
actor_rate = 5
delta = 0.6
noise = 0.5
tie_noise = 0.001
actor_limit = 50
t_ini = 0.2
t_min = 0.04
pr_min = 0.8
arm_alpha = 0.25
arm_gamma = 0.0625
arm_eta = 0.03125
prune_at = 3
neurons = 64
width = 10
lanes = 2
centre_frac = 6
[modules.goal_seeking]
neurons = 32
lfsr_seed = 1234
ranges = [[-60, 60], [-40, 40]]
"""
    cfg = parse_config(text, "t.toml")
    assert cfg.seed == 7 and cfg.senses.rho1 == 120 and cfg.senses.u_zero == 0
    mc = cfg.module("goal_seeking", 2, ((-90, 90), (-40, 40)))
    assert mc.shape.neurons == 32 and mc.shape.width == 10 and mc.shape.lanes == 2
    assert mc.shape.centre_frac == 6 and mc.ranges == ((-60, 60), (-40, 40))
    assert mc.arm.seed == 1234 and mc.arm.t_ini == 0.2 and mc.arm.t_min == 0.04
    assert mc.arm.pr_min == 0.8 and mc.arm.alpha == 0.25 and mc.arm.gamma == 0.0625
    assert mc.arm.eta == 0.03125 and mc.arm.prune_at == 3
    lc = mc.learner
    assert (lc.beta, lc.lam, lc.discount, lc.actor_rate, lc.delta, lc.noise, lc.tie_noise,
            lc.actor_limit) == (0.2, 0.3, 0.4, 5.0, 0.6, 0.5, 0.001, 50.0)
    other = cfg.module("cruise", 2, ((0, 660), (0, 660)), 3)
    assert other.shape.neurons == 64
    assert set(LEARNING_KEYS) <= set(t.split(" =")[0] for t in text.split("\n"))
    # and an agent built from it runs
    agent = make_agent("model", cfg)
    regs = agent.templates["goal_seeking"].driver.registers()
    assert regs["PRUNE_AT"] == 3 and regs["LFSR"] == 1234


@pytest.mark.parametrize("text,words", [
    ("colour = 1", ["unknown key 'colour'"]),
    ("[learning]\nbeta = 'fast'", ["[learning] beta", "allowed"]),
    ("[learning]\nbeta = 0", ["[learning] beta"]),
    ("[learning]\nlambda = 1.5", ["lambda"]),
    ("[learning]\nneurons = 3000", ["neurons"]),
    ("[learning]\nneurons = 12.5", ["neurons", "integer"]),
    ("[learning]\narm_alpha = 2", ["alpha"]),
    ("[learning]\nspeed = 3", ["unknown key 'speed'"]),
    ("[senses]\nrho9 = 3", ["unknown key 'rho9' in [senses]"]),
    ("[senses]\nu_zero = 0.5", ["u_zero"]),
    ("[senses]\nrho1 = true", ["rho1"]),
    ("[modules.cruise]\nranges = [[0, 660]]", ["ranges", "allowed: 2"]),
    ("[modules.cruise]\nranges = 5", ["ranges"]),
    ("[modules.cruise]\nlfsr_seed = 0", ["lfsr_seed"]),
    ("[modules.cruise]\nwings = 2", ["unknown key 'wings'"]),
    ("seed = -1", ["seed"]),
    ("seed = [", ["not valid TOML"]),
])
def test_bad_configs_name_file_and_key(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(MbaError) as err:
        cfg = load_config(path)
        make_agent("model", cfg)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg
    for w in words:
        assert w in msg, msg


def test_unknown_module_in_config(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text("[modules.dancing]\nneurons = 16\n")
    with pytest.raises(MbaError, match=r"\[modules.dancing\] is not a module"):
        make_agent("model", load_config(path))


def test_missing_config_file(tmp_path):
    with pytest.raises(MbaError, match="no such configuration file"):
        load_config(tmp_path / "none.toml")


def test_cli_uses_a_config_file(tmp_path, capsys):
    cfg = tmp_path / "small.toml"
    cfg.write_text("[learning]\nneurons = 32\n")
    out = tmp_path / "c.npz"
    assert main(["train", "--scenario", "open_place", "--episodes", "1", "--out", str(out),
                 "--config", str(cfg), "--quiet"]) == 0
    from firmware import load_checkpoint
    assert load_checkpoint(out).states["goal_seeking"]["table"].shape == (32, 5)
    cfg.write_text("[learning]\nnoise = -1\n")
    assert main(["train", "--scenario", "open_place", "--episodes", "1", "--out", str(out),
                 "--config", str(cfg), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "noise" in err and str(cfg) in err


def test_importing_the_firmware_loads_no_rtl_no_world():
    # The static layers are import-linter's (pyproject.toml); this checks what loads.
    code = ("import sys, firmware, firmware.agent, firmware.checkpoint; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'amaranth', 'sim', 'cocotb'}), "
            "sorted(m for m in sys.modules if m.startswith('hdl.') "
            "and not m.startswith('hdl.contract')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[] []"
