"""``mba sweep``: the sweep file, its runs, and Dask running them (sim/sweep/)."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hdl.flow.tools import verilator_env
from sim.cli import main
from sim.evaluate import evaluate_starts, records_csv, train_agent
from sim.sweep import load_sweep, parse_sweep, run_sweep
from sim.sweep.engine import evaluate_run

ROOT = Path(__file__).resolve().parents[2]

#: The must-show sweep: 2 scenarios x 3 seeds x 2 values of one constant.
SMALL = """
[sweep]
description = "CI: two scenarios, three seeds, two values of T_min"
seeds = 3
starts = 2
policies = ["arm"]

[[scenario]]
name = "open_place"
episodes = 2

[[scenario]]
name = "simple_workspace"
episodes = 1

[grid]
"learning.t_min" = [0.03, 0.05]
"""


def write(tmp_path, text, name="sweep.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ---------------------------------------------------------------- the sweep file
BAD = [
    ("[sweep]\nseeds = 0\n", "[sweep] seeds = 0 is not allowed"),
    ("[sweep]\nseeds = [1, 1]\n", "[sweep] seeds = [1, 1] is not allowed"),
    ("[sweep]\nstarts = 1.5\n", "[sweep] starts = 1.5 is not allowed"),
    ("[sweep]\npolicies = [\"arm\", \"grid:x\"]\n", "[sweep] policies"),
    ("[sweep]\npolicies = [\"grid:08\"]\n", "[sweep] policies"),
    ("[sweep]\nseeds = [18446744073709551616]\n", "[sweep] seeds"),
    ("[sweep]\npolicies = [\"grid:3\"]\n[[scenario]]\nname = \"open_place\"\nepisodes = 1\n"
     "[grid]\n\"learning.lanes\" = [4]\n", "policy grid:3"),
    ("[sweep]\nbackends = [\"spice\"]\n", "[sweep] backends"),
    ("[sweep]\nbackends = [\"amaranth\"]\n", "allowed: a list of model, icarus, verilator"),
    ("[sweep]\nlearning = [\"on\"]\n", "[sweep] learning"),
    ("[sweep]\ncolour = 1\n", "unknown key 'colour' in [sweep]"),
    ("[sweep]\nconfig = \"nope.toml\"\n[[scenario]]\nname = \"open_place\"\nepisodes = 1\n",
     "[sweep] config = 'nope.toml': no such file"),
    ("[protocol]\ndropout = 1.0\n", "[protocol] dropout = 1.0 is not allowed"),
    ("[protocol]\nstart_jitter = [1]\n", "[protocol] start_jitter"),
    ("", "missing key 'scenario' at the top level"),
    ("[[scenario]]\nname = \"moon\"\nepisodes = 1\n", "[[scenario]] number 1: name = 'moon'"),
    ("[[scenario]]\nname = \"open_place\"\n", "missing key 'episodes' in [[scenario]] number 1"),
    ("[[scenario]]\nname = \"open_place\"\nfile = \"x.toml\"\nepisodes = 1\n",
     "names name and file"),
    ("[[scenario]]\nfamily = \"caves\"\nepisodes = 1\ntrain_maps = [0, 2]\ntest_maps = [5, 6]\n",
     "family = 'caves'"),
    ("[[scenario]]\nfamily = \"rooms\"\nepisodes = 1\ntrain_maps = [0, 5]\ntest_maps = [4, 6]\n",
     "train_maps and test_maps overlap"),
    ("[[scenario]]\nfamily = \"rooms\"\nepisodes = 1\ntrain_maps = [3, 3]\ntest_maps = [4, 6]\n",
     "train_maps = [3, 3] is not allowed"),
    ("[[scenario]]\nname = \"open_place\"\nepisodes = 1\n[[scenario]]\nname = \"open_place\"\n"
     "episodes = 2\n", "scenario open_place is named twice"),
    ("[[scenario]]\nname = \"open_place\"\nepisodes = 1\n[grid]\n\"learning.colour\" = [1, 2]\n",
     "colour"),
    ("[[scenario]]\nname = \"open_place\"\nepisodes = 1\n[grid]\n\"speed\" = [1, 2]\n",
     "[grid] 'speed': unknown key"),
    ("[[scenario]]\nname = \"open_place\"\nepisodes = 1\n[grid]\n\"learning.t_min\" = []\n",
     "[grid] learning.t_min = [] is not allowed"),
    ("[[scenario]]\nname = \"open_place\"\nepisodes = 1\n[grid]\n\"learning.beta\" = [0.1, 7.0]\n",
     "point 1"),
    ("[[scenario]]\nname = \"open_place\"\nepisodes = 1\n[[point]]\n\"senses.rho1\" = 1.0\n"
     "[[point]]\n\"senses.rho1\" = 1.0\n", "point 1 repeats point 0"),
    ("[[scenario]]\nname = \"open_place\"\nepisodes = 1\n[[point]]\n"
     "\"modules.wings.neurons\" = 8\n", "wings"),
    ("[[scenario]]\nname = \"open_place\"\nepisodes = 1\n[grid]\nepisodes = [1, -2]\n",
     "point 1 episodes = -2 is not allowed"),
    ("[sweep\n", "not valid TOML"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_sweep_files_get_one_error_naming_the_key(tmp_path, capsys, text, message):
    path = write(tmp_path, text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mba: error: ")
    assert message in err and str(path) in err
    assert not (tmp_path / "out").exists()          # nothing written


def test_plan_counts_and_writes_nothing(tmp_path, capsys):
    path = write(tmp_path, SMALL.replace('policies = ["arm"]', 'policies = ["arm", "untrained"]'))
    assert main(["sweep", str(path), "--plan", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out.splitlines()
    got = {line[:20].strip(): int(line[20:]) for line in out[1:]}
    # 2 scenarios x 2 policies x 2 points x 3 seeds; untrained is arm's 0-episode agent
    assert got == {"runs": 24, "trainings": 24, "training episodes": 2 * 3 * (2 + 1),
                   "evaluation episodes": 24 * 2 * 2, "generated maps": 0}
    assert not (tmp_path / "out").exists()


def test_runs_share_trainings_and_rtl_less_policies_stay_on_the_model(tmp_path):
    s = parse_sweep(SMALL.replace('policies = ["arm"]',
                                  'policies = ["arm", "untrained", "grid:4", "reference"]\n'
                                  'backends = ["model", "verilator"]'), base_dir=tmp_path)
    runs = s.runs()
    ids = [r.id for r in runs]
    assert len(ids) == len(set(ids))
    # arm and untrained on both backends, the grid on the model only, per point; the
    # oracle on the model, once for both points
    assert len(runs) == 2 * 3 * (2 * (2 + 2 + 1) + 1)
    assert {r.backend for r in runs if r.policy in ("grid:4", "reference")} == {"model"}
    by = {(r.scenario.id, r.policy, r.backend, r.point, r.seed): r for r in runs}
    a = by[("open_place", "arm", "model", 1, 2)]
    assert by[("open_place", "arm", "verilator", 1, 2)].training == a.training
    u = by[("open_place", "untrained", "model", 1, 2)].training
    assert (u.key, u.episodes) == (a.training.key, 0)          # arm's chain starts there
    g = by[("open_place", "grid:4", "model", 1, 2)].training
    assert g.key != a.training.key
    assert by[("open_place", "reference", "model", 0, 2)].training is None
    assert by[("open_place", "arm", "model", 0, 2)].training.key != a.training.key
    assert s.swept == ("learning.t_min",)


def test_runs_that_would_be_equal_are_one(tmp_path):
    """The oracle ignores every point, the untrained agent the episodes: one run each
    per scenario and seed, standing for all the points."""
    s = parse_sweep(SMALL.replace('policies = ["arm"]', 'policies = ["arm", "untrained", '
                                  '"reference"]').replace('"learning.t_min" = [0.03, 0.05]',
                                                          '"learning.t_min" = [0.03, 0.05]\n'
                                                          'episodes = [1, 3]'),
                    base_dir=tmp_path)
    runs = s.runs()
    ref = [r for r in runs if r.policy == "reference"]
    assert len(ref) == 2 * 3 and all(r.points == (0, 1, 2, 3) for r in ref)
    unt = [r for r in runs if r.policy == "untrained"]
    assert len(unt) == 2 * 2 * 3                    # per T_min, not per episodes
    assert {r.points for r in unt} == {(0, 1), (2, 3)}
    assert len([r for r in runs if r.policy == "arm"]) == 2 * 4 * 3
    p = ref[0].params(s)
    assert p["learning.t_min"] == "" and p["episodes"] == 0
    assert unt[0].params(s)["learning.t_min"] == 0.03


def test_swept_keys_show_their_value_at_every_point(tmp_path):
    s = parse_sweep(SMALL.replace('[grid]\n"learning.t_min" = [0.03, 0.05]',
                                  '[[point]]\n"modules.cruise.neurons" = 64\n[[point]]\n'
                                  '"learning.t_min" = 0.04'), base_dir=tmp_path)
    assert s.swept == ("modules.cruise.neurons", "learning.t_min")
    vals = {r.point: r.params(s) for r in s.runs()}
    assert vals[0]["modules.cruise.neurons"] == 64 and vals[0]["learning.t_min"] == 0.05
    assert vals[1]["modules.cruise.neurons"] == 128 and vals[1]["learning.t_min"] == 0.04


def test_the_digest_is_the_content_not_the_comments(tmp_path):
    base = parse_sweep(SMALL, base_dir=tmp_path).digest
    assert parse_sweep("# a comment\n" + SMALL.replace("CI: two", "two"),
                       base_dir=tmp_path).digest == base
    assert parse_sweep(SMALL.replace("0.05]", "0.06]"), base_dir=tmp_path).digest != base
    # the grid's keys in another order are other points: another sweep
    two = SMALL.replace('"learning.t_min" = [0.03, 0.05]',
                        '"learning.t_min" = [0.03, 0.05]\n"senses.rho1" = [90.0, 110.0]')
    swapped = SMALL.replace('"learning.t_min" = [0.03, 0.05]',
                            '"senses.rho1" = [90.0, 110.0]\n"learning.t_min" = [0.03, 0.05]')
    assert parse_sweep(two, base_dir=tmp_path).digest != \
        parse_sweep(swapped, base_dir=tmp_path).digest
    sc = tmp_path / "map.toml"
    from sim.world.scenario import load_scenario
    sc.write_text(load_scenario("open_place").to_toml())
    text = SMALL.replace('name = "simple_workspace"', 'file = "map.toml"')
    one = parse_sweep(text, base_dir=tmp_path).digest
    sc.write_text(sc.read_text().replace("[goal]", "[goal]\n# moved", 1))
    assert parse_sweep(text, base_dir=tmp_path).digest != one


# ---------------------------------------------------------------- running it
@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """The must-show sweep, run by ``mba sweep`` on a 2-worker LocalCluster."""
    d = tmp_path_factory.mktemp("small")
    path = write(d, SMALL)
    assert main(["sweep", str(path), "--out", str(d / "out"), "--workers", "2",
                 "--no-progress"]) == 0
    return path, d / "out"


def test_small_sweep_writes_its_tables_and_plot(small_sweep):
    path, out = small_sweep
    runs = read_csv(out / "runs.csv")
    assert len(runs) == 2 * 3 * 2 * 2                  # runs x learning on/off
    assert {r["status"] for r in runs} == {"done"}
    assert {r["learning.t_min"] for r in runs} == {"0.03", "0.05"}
    assert {r["scenario"] for r in runs} == {"open_place", "simple_workspace"}
    assert json.loads((out / "runs.json").read_text())[0]["run_id"] == runs[0]["run_id"]
    points = read_csv(out / "points.csv")
    assert len(points) == 2 * 2 * 2                    # scenario x value x learning
    for p in points:
        assert p["seeds"] == "3" and p["runs"] == "6"
        assert float(p["ci95_low"]) <= float(p["success"]) <= float(p["ci95_high"])
        assert int(p["neurons_goal_seeking"].split(".")[0]) > 0
        assert float(p["train_s"]) > 0
    episodes = read_csv(out / "episodes.csv")
    assert len(episodes) == 2 * 3 * 2 * 2 * 2          # ... x starts
    png = (out / "plots" / "success-vs-learning.t_min.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 10_000


def test_a_run_is_exactly_the_protocol_by_hand(small_sweep):
    """What the sweep wrote for one run is what the protocol's functions give when
    called directly: training with the point's T_min, then the starts."""
    path, out = small_sweep
    s = load_sweep(path)
    run = next(r for r in s.runs() if r.id == "open_place.arm.model.p1.s2")
    _, ck = train_agent("open_place", 2, 2, None, s.protocol, s.configs[1])
    assert ck.config.module_keys("cruise")["t_min"] == 0.05
    cases = [("open_place", 2, j, learn) for learn in (True, False) for j in range(2)]
    want = records_csv(evaluate_starts(ck, cases, s.protocol))
    assert (out / run.id / "records.csv").read_text() == want


def test_a_rerun_skips_complete_runs_and_another_sweep_is_refused(small_sweep, capsys):
    path, out = small_sweep
    before = {p: p.stat().st_mtime_ns for p in out.glob("*/run.json")}
    assert len(before) == 12
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1",
                 "--no-progress"]) == 0
    assert "12 complete before, 0 to run" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/run.json")} == before
    other = write(path.parent, SMALL.replace("0.05]", "0.07]"), "other.toml")
    assert main(["sweep", str(other), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds the results of sweep" in err and "other.toml" in err
    foreign = path.parent / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main(["sweep", str(path), "--out", str(foreign)]) == 2
    assert "is not empty and holds no sweep.json" in capsys.readouterr().err
    assert (foreign / "notes.txt").read_text() == "mine"


@pytest.mark.slow
def test_records_do_not_depend_on_workers_or_order(small_sweep, tmp_path):
    """One worker (so another order of completion, and every run on one process) against
    two: the same bytes."""
    path, out = small_sweep
    s = load_sweep(path)
    res = run_sweep(s, tmp_path / "one", workers=1, progress=False, log=lambda m: None)
    assert len(res.done) == 12
    for run in s.runs():
        assert (tmp_path / "one" / run.id / "records.csv").read_bytes() == \
            (out / run.id / "records.csv").read_bytes()


def test_chained_training_is_the_long_training(tmp_path):
    """A sweep over episodes trains 3 episodes on from its 1-episode agent: the
    records equal those of 3 episodes trained in one go."""
    text = SMALL.replace('"learning.t_min" = [0.03, 0.05]', "episodes = [1, 3]") \
        .replace("seeds = 3", "seeds = [4]")
    s = parse_sweep(text, base_dir=tmp_path)
    res = run_sweep(s, tmp_path / "out", workers=1, progress=False, log=lambda m: None)
    assert not res.failed
    assert len(list((tmp_path / "out" / "checkpoints").glob("*.npz"))) == 4
    _, ck = train_agent("simple_workspace", 3, 4, None, s.protocol, s.configs[1])
    cases = [("simple_workspace", 4, j, learn) for learn in (True, False) for j in range(2)]
    assert (tmp_path / "out" / "simple_workspace.arm.model.p1.s4" / "records.csv").read_text() \
        == records_csv(evaluate_starts(ck, cases, s.protocol))


def test_a_family_trains_on_its_maps_and_runs_on_unseen_ones(tmp_path):
    from sim.maps import generate_feasible
    text = """
[sweep]
seeds = 1
starts = 1
policies = ["arm", "reference"]
[[scenario]]
family = "rooms"
train_maps = [0, 2]
test_maps = [1000, 1002]
episodes = 2
"""
    s = parse_sweep(text, base_dir=tmp_path)
    res = run_sweep(s, tmp_path / "out", workers=2, progress=False, log=lambda m: None)
    assert sorted(res.done) == ["rooms.arm.model.p0.s0", "rooms.reference.model.p0.s0"]
    maps = [generate_feasible("rooms", k)[0] for k in (0, 1, 1000, 1001)]
    for rid in res.done:
        rows = read_csv(tmp_path / "out" / rid / "records.csv")
        assert [r["scenario"] for r in rows] == [maps[2].name, maps[3].name] * 2
    _, ck = train_agent(maps[:2], 2, 0, None, s.protocol)
    cases = [(m, 0, 0, learn) for learn in (True, False) for m in maps[2:]]
    assert (tmp_path / "out" / "rooms.arm.model.p0.s0" / "records.csv").read_text() == \
        records_csv(evaluate_starts(ck, cases, s.protocol))


def test_on_a_running_scheduler(tmp_path):
    """``--scheduler``: the same sweep on a cluster started elsewhere."""
    from distributed import LocalCluster
    text = SMALL.replace("seeds = 3", "seeds = 1").replace("[0.03, 0.05]", "[0.05]")
    path = write(tmp_path, text)
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": ":0"}) as cluster:
        assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                     cluster.scheduler_address, "--no-progress"]) == 0
    assert len(read_csv(tmp_path / "out" / "runs.csv")) == 2 * 2


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_error(tmp_path, capsys):
    path = write(tmp_path, SMALL)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                 "tcp://127.0.0.1:9"]) == 2
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                 "tcp://host:notaport"]) == 2
    assert "--scheduler tcp://host:notaport: cannot connect" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()           # nothing written


def test_a_local_cluster_that_fails_to_start_is_tried_again(tmp_path, capsys, monkeypatch):
    """distributed's IO loop can miss its fixed 10 s start on a loaded machine (CI)."""
    import distributed
    real, calls = distributed.LocalCluster, []

    def flaky(*args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            raise AssertionError                     # what LoopRunner raised in CI
        return real(*args, **kwargs)

    text = SMALL.replace("seeds = 3", "seeds = 1").replace("[0.03, 0.05]", "[0.05]")
    path = write(tmp_path, text)
    monkeypatch.setattr(distributed, "LocalCluster", flaky)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1",
                 "--no-progress"]) == 0
    assert "the local cluster did not start (AssertionError: ); trying again" in \
        capsys.readouterr().err
    assert len(calls) == 2 and len(read_csv(tmp_path / "out" / "runs.csv")) == 2 * 2

    def broken(*args, **kwargs):
        raise RuntimeError("Nanny failed to start.")

    monkeypatch.setattr(distributed, "LocalCluster", broken)
    assert main(["sweep", str(path), "--out", str(tmp_path / "new"), "--workers", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == ("mba: error: a local Dask cluster of 2 workers did not start in 3 "
                       "attempts (last: RuntimeError: Nanny failed to start.); allowed: "
                       "fewer --workers, or --scheduler ADDRESS of a running cluster")
    assert not (tmp_path / "new").exists()           # nothing written


def test_a_sweep_of_a_declared_agent(tmp_path, capsys):
    """``--agent`` or ``[sweep] agent``: every run trains that declaration; its digest is
    the sweep's; its modules' keys may be swept."""
    from firmware.checkpoint import load_checkpoint
    seven = ROOT / "examples" / "corridor_following.toml"
    text = SMALL.replace("seeds = 3", "seeds = 1").replace("[0.03, 0.05]", "[0.05]") \
        .replace('[[scenario]]\nname = "simple_workspace"\nepisodes = 1\n', "")
    paper = parse_sweep(text, base_dir=tmp_path)
    s = parse_sweep(text, base_dir=tmp_path, agent=str(seven))
    (tmp_path / "seven.toml").write_bytes(seven.read_bytes())
    named = parse_sweep(text.replace("[sweep]\n", '[sweep]\nagent = "seven.toml"\n'),
                        base_dir=tmp_path)
    assert s.agent.name == named.agent.name == "corridor_following"
    assert s.digest == named.digest != paper.digest
    assert parse_sweep(text.replace("[sweep]\n", '[sweep]\nagent = "mba"\n'),
                       base_dir=tmp_path).digest == paper.digest
    swept = text.replace('"learning.t_min" = [0.05]', '"modules.corridor_following.neurons" = [64]')
    assert parse_sweep(swept, base_dir=tmp_path, agent=str(seven)).configs[0] \
        .modules["corridor_following"]["neurons"] == 64
    path = write(tmp_path, swept)
    assert main(["sweep", str(path), "--plan"]) == 2
    assert "[modules.corridor_following] is not a module of the agent" in \
        capsys.readouterr().err
    res = run_sweep(s, tmp_path / "out", workers=1, progress=False, log=lambda m: None)
    assert len(res.done) == 1 and not res.failed
    (ck_path,) = (tmp_path / "out" / "checkpoints").glob("*.npz")
    assert load_checkpoint(ck_path).declaration == s.agent
    run = json.loads((tmp_path / "out" / res.done[0] / "run.json").read_text())
    assert list(run["neurons"]) == [m.name for m in s.agent.modules]


# ---------------------------------------------------------------- failures, Ctrl-C
def dying_evaluate(run, *args, **kwargs):
    """The real run task, except that run ...s1 kills its worker process."""
    if run["id"].endswith(".s1"):
        os._exit(3)
    return evaluate_run(run, *args, **kwargs)


@pytest.mark.slow
def test_a_dying_worker_loses_only_its_run(tmp_path):
    import cloudpickle
    import dask
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    text = SMALL.replace("[0.03, 0.05]", "[0.05]").replace("seeds = 3", "seeds = 2") \
        .replace('[[scenario]]\nname = "simple_workspace"\nepisodes = 1\n', "")
    s = parse_sweep(text, base_dir=tmp_path)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        res = run_sweep(s, tmp_path / "out", workers=2, progress=False, evaluate=dying_evaluate,
                        log=lambda m: None)
    assert res.failed == ["open_place.arm.model.p0.s1"]
    assert res.done == ["open_place.arm.model.p0.s0"]
    err = json.loads((tmp_path / "out" / res.failed[0] / "failed.json").read_text())
    assert "KilledWorker" in err["error"]
    rows = read_csv(tmp_path / "out" / "runs.csv")
    assert [r["status"] for r in rows] == ["done", "done", "failed"]
    # a rerun (with the real task) finishes it and keeps the other
    again = run_sweep(s, tmp_path / "out", workers=1, progress=False, log=lambda m: None)
    assert again.skipped == ["open_place.arm.model.p0.s0"] and not again.failed
    assert not (tmp_path / "out" / res.failed[0] / "failed.json").exists()


@pytest.mark.slow
def test_interrupted_sweep_resumes_without_redoing_runs(tmp_path):
    """Ctrl-C in the middle, then the same command: every run done once."""
    text = SMALL.replace("seeds = 3", "seeds = 6")
    path = write(tmp_path, text)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "sim.cli", "sweep", str(path), "--out", str(out),
           "--workers", "1", "--no-progress"]
    # SIGINT as a terminal gives it, whatever the test runner inherited (a shell's
    # background job ignores SIGINT, and its children with it)
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while len(list(out.glob("*/run.json"))) < 3:
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == 130, err
    assert "interrupted:" in err and "run the same command again" in err
    first = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/run.json")}
    total = len(load_sweep(path).runs())
    assert 3 <= len(first) < total
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"{len(first)} complete before, {total - len(first)} to run" in done.stderr
    now = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/run.json")}
    assert len(now) == total
    assert all(now[k] == v for k, v in first.items())
    assert len(read_csv(out / "runs.csv")) == 2 * total


# ---------------------------------------------------------------- the RTL
@pytest.mark.skipif(verilator_env() is None, reason="the verilator wheel is not installed")
@pytest.mark.slow
def test_runs_on_verilator_equal_the_model_in_lockstep(tmp_path):
    text = SMALL.replace("seeds = 3", "seeds = [1]").replace("starts = 2", "starts = 1") \
        .replace('policies = ["arm"]', 'policies = ["arm"]\nbackends = ["model", "verilator"]'
                 "\nlearning = [false]").replace("[0.03, 0.05]", "[0.05]") \
        .replace('[[scenario]]\nname = "simple_workspace"\nepisodes = 1\n', "")
    s = parse_sweep(text, base_dir=tmp_path)
    res = run_sweep(s, tmp_path / "out", workers=2, progress=False, log=lambda m: None)
    assert sorted(res.done) == ["open_place.arm.model.p0.s1", "open_place.arm.verilator.p0.s1"]
    m, v = ((tmp_path / "out" / rid / "records.csv").read_text() for rid in sorted(res.done))
    assert m == v and m.count("\n") == 2
    # one training for both
    assert len(list((tmp_path / "out" / "checkpoints").glob("*.npz"))) == 1


def test_two_swept_keys_give_a_heat_map(tmp_path):
    """The plots of a sweep over two keys, from its points (no runs needed)."""
    from sim.sweep.report import plots
    s = parse_sweep(SMALL.replace('"learning.t_min" = [0.03, 0.05]',
                                  '"learning.t_min" = [0.03, 0.05]\n"learning.lanes" = [1, 4]'),
                    base_dir=tmp_path)
    assert s.swept == ("learning.t_min", "learning.lanes")
    points = [{"scenario": sc, "policy": "arm", "backend": "model", "point": k,
               "episodes": 2, **s.points[k], "learning": learn, "runs": 6, "reached": k + 2,
               "bumps": 1.0}
              for sc in ("open_place", "simple_workspace") for k in range(4)
              for learn in (True, False)]
    out = plots(points, s)
    assert sorted(out) == ["heatmap-learning.t_min-learning.lanes-arm.png",
                           "success-vs-learning.lanes.png", "success-vs-learning.t_min.png"]
    assert all(png.startswith(b"\x89PNG") for png in out.values())
