"""Checkpoints and ``mba train``: round trip, resume, and one clear line for bad files."""

import io
import json
import zipfile

import numpy as np
import pytest

from sim.cli import main
from hdl.contract.errors import MbaError
from firmware import AgentConfig, load_checkpoint, restore, save_checkpoint
from firmware.checkpoint import FORMAT, VERSION
from sim.world import World
from sim.cosim.backends import make_agent
from sim.loop import run_episode
from sim.train import train


def arrays(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def test_round_trip_restores_everything(tmp_path):
    agent = make_agent("model", AgentConfig().with_seed(3))
    world = World("simple_workspace", seed=0)
    for ep in range(2):
        run_episode(agent, world, rng=np.random.default_rng([0, ep]))
    path = tmp_path / "a.npz"
    save_checkpoint(path, agent, {"episodes": 2})
    ck = load_checkpoint(path)
    assert ck.names == [d.name for d in agent.declarations]
    assert ck.info["episodes"] == 2
    assert ck.config.to_dict() == agent.config.to_dict()
    # every decoder's table, registers, v and w, and the noise generator
    twin = make_agent("model", AgentConfig().with_seed(99))
    restore(twin, ck)
    for name, t in agent.templates.items():
        u = twin.templates[name]
        assert u.driver.read_table() == t.driver.read_table()
        assert u.driver.registers() == t.driver.registers()
        assert np.array_equal(u.critic.v, t.critic.v) and np.array_equal(u.actor.w, t.actor.w)
    # ... so both go on exactly alike
    a = run_episode(agent, World("simple_workspace", seed=0), rng=np.random.default_rng(5),
                    record=True)
    b = run_episode(twin, World("simple_workspace", seed=0), rng=np.random.default_rng(5),
                    record=True)
    assert a.trace == b.trace


def test_resume_continues_learning_exactly(tmp_path):
    one = train("simple_workspace", 4, seed=1, out=tmp_path / "one.npz")
    half = train("simple_workspace", 2, seed=1, out=tmp_path / "half.npz")
    rest = train("simple_workspace", 2, checkpoint=tmp_path / "half.npz",
                 out=tmp_path / "rest.npz")
    assert rest.info["episodes"] == 4 and len(rest.info["history"]) == 4
    assert [h["steps"] for h in one.history] == [h["steps"] for h in half.history + rest.history]
    x, y = arrays(tmp_path / "one.npz"), arrays(tmp_path / "rest.npz")
    assert x.keys() == y.keys()
    for k in x:
        assert np.array_equal(x[k], y[k]), k
    # and the weights moved from the half-way checkpoint: it learned on
    h = arrays(tmp_path / "half.npz")
    assert not np.array_equal(h["goal_seeking.w"], y["goal_seeking.w"])


def test_cli_train_and_resume(tmp_path, capsys):
    out = tmp_path / "run" / "gs.npz"
    assert main(["train", "--scenario", "open_place", "--episodes", "2", "--out", str(out),
                 "--seed", "4", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "trained 2 episodes" in text and f"wrote {out}" in text
    ck = load_checkpoint(out)
    meta = json.loads(str(arrays(out)["meta"]))
    assert meta["format"] == FORMAT and meta["version"] == VERSION
    assert meta["config"]["seed"] == 4
    assert ck.states["goal_seeking"]["table"][:, 0].sum() > 0     # neurons in use
    more = tmp_path / "gs2.npz"
    assert main(["train", "--scenario", "open_place", "--episodes", "1", "--out", str(more),
                 "--checkpoint", str(out), "--quiet"]) == 0
    assert load_checkpoint(more).info["episodes"] == 3


def _valid(tmp_path):
    path = tmp_path / "good.npz"
    agent = make_agent("model", AgentConfig().with_learning(neurons=16))
    save_checkpoint(path, agent, {"episodes": 0})
    return path


def _rewrite(src, dst, change):
    data = arrays(src)
    change(data)
    buf = io.BytesIO()
    np.savez(buf, **data)
    dst.write_bytes(buf.getvalue())
    return dst


def _bad_files(tmp_path):
    good = _valid(tmp_path)
    raw = good.read_bytes()
    meta = json.loads(str(arrays(good)["meta"]))
    bad = {}
    bad["truncated"] = tmp_path / "trunc.npz"
    bad["truncated"].write_bytes(raw[: len(raw) // 2])
    bad["empty"] = tmp_path / "empty.npz"
    bad["empty"].write_bytes(b"")
    bad["junk"] = tmp_path / "junk.npz"
    bad["junk"].write_bytes(b"\x93NUMPY not really" * 10)
    bad["missing"] = tmp_path / "nothere.npz"
    bad["foreign zip"] = tmp_path / "other.npz"
    with zipfile.ZipFile(bad["foreign zip"], "w") as z:
        z.writestr("hello.txt", "hi")

    def version(d):
        d["meta"] = np.array(json.dumps({**meta, "version": 99}))
    bad["version"] = _rewrite(good, tmp_path / "v99.npz", version)

    def no_w(d):
        del d["cruise.w"]
    bad["missing array"] = _rewrite(good, tmp_path / "now.npz", no_w)

    def shape(d):
        d["cruise.v"] = np.zeros(17)
    bad["shape"] = _rewrite(good, tmp_path / "shape.npz", shape)

    def nan(d):
        d["cruise.v"] = np.full(16, np.nan)
    bad["nan"] = _rewrite(good, tmp_path / "nan.npz", nan)

    def table(d):
        t = d["goal_seeking.table"].copy()
        t[0, 0] = 7
        d["goal_seeking.table"] = t
    bad["table values"] = _rewrite(good, tmp_path / "table.npz", table)

    def config(d):
        d["meta"] = np.array(json.dumps({**meta, "config": {**meta["config"], "colour": 1}}))
    bad["config"] = _rewrite(good, tmp_path / "config.npz", config)

    def pickled(d):
        d["cruise.w"] = np.array([{"a": 1}], dtype=object)
    try:
        _rewrite(good, tmp_path / "pickle.npz", pickled)
        bad["pickled"] = tmp_path / "pickle.npz"
    except ValueError:
        pass
    return good, bad


def test_bad_checkpoints_give_one_line(tmp_path):
    good, bad = _bad_files(tmp_path)
    load_checkpoint(good)
    for what, path in bad.items():
        with pytest.raises(MbaError) as err:
            load_checkpoint(path)
        msg = str(err.value)
        assert "\n" not in msg and str(path) in msg, (what, msg)


def test_mismatched_checkpoint(tmp_path):
    good = _valid(tmp_path)                                    # N = 16
    agent = make_agent("model", AgentConfig().with_learning(neurons=32))
    with pytest.raises(MbaError, match="mismatched checkpoint.*N=16.*N=32"):
        restore(agent, load_checkpoint(good))
    from firmware import GOAL_SEEKING
    alone = make_agent("model", AgentConfig().with_learning(neurons=16), modules=(GOAL_SEEKING,))
    with pytest.raises(MbaError, match="mismatched checkpoint"):
        restore(alone, load_checkpoint(good))


def test_cli_reports_bad_checkpoints_without_traceback(tmp_path, capsys):
    _, bad = _bad_files(tmp_path)
    out = tmp_path / "out.npz"
    out.write_bytes(b"precious")
    for what, path in bad.items():
        rc = main(["train", "--scenario", "open_place", "--episodes", "1", "--out", str(out),
                   "--checkpoint", str(path), "--quiet"])
        err = capsys.readouterr().err
        assert rc == 2, what
        assert err.count("\n") == 1 and err.startswith("mba: error: ") and "Traceback" not in err
        assert out.read_bytes() == b"precious"                # nothing written over
    cfg = tmp_path / "c.toml"
    cfg.write_text("[learning]\nneurons = 64\n")
    rc = main(["train", "--scenario", "open_place", "--episodes", "1", "--out", str(out),
               "--checkpoint", str(_valid(tmp_path)), "--config", str(cfg), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "mismatched checkpoint" in err and err.count("\n") == 1


def test_cli_rejects_bad_arguments(tmp_path, capsys):
    for argv in (["--episodes", "0"], ["--episodes", "1", "--max-steps", "0"],
                 ["--episodes", "1", "--noise", "-1"]):
        rc = main(["train", "--scenario", "open_place", "--out", str(tmp_path / "x.npz"),
                   "--quiet", *argv])
        assert rc == 2 and capsys.readouterr().err.count("\n") == 1
    rc = main(["train", "--scenario", "nowhere", "--episodes", "1", "--out",
               str(tmp_path / "x.npz"), "--quiet"])
    assert rc == 2 and "nowhere" in capsys.readouterr().err
    rc = main(["train", "--scenario", "open_place", "--episodes", "1", "--out", str(tmp_path),
               "--quiet"])
    assert rc == 2 and "directory" in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()
