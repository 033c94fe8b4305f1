"""The evaluation protocol (sim/evaluate.py), bump loops, the fixed-grid agent, the
bump penalty, and the paper's scenarios (b) and (c) as hard as the paper's."""

import math

import numpy as np
import pytest

from firmware.config import AgentConfig
from hdl.contract.errors import MbaError
from sim.cosim.backends import make_agent, parse_decoder
from sim.evaluate import (Protocol, aggregate, evaluate_agent, evaluate_cell,
                          evaluate_reference, train_policy, wilson_interval)
from sim.loop import run_episode
from sim.world.metrics import bump_loops
from sim.world.scenario import load_scenario, make_scenario
from sim.world.world import World


def test_wilson_interval_matches_published_values():
    # Wilson 95% for 9/10: 0.596 to 0.982; for 0/10: 0 to 0.278; 10/10: 0.722 to 1
    assert wilson_interval(9, 10) == pytest.approx((0.5958, 0.9821), abs=1e-3)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-3)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-3)


def test_bump_loops_counts_tight_bursts_once():
    burst = [(100, 0, 0), (130, 20, 0), (160, 0, 20), (190, 10, 10)]   # one long loop
    assert bump_loops(burst) == 1
    spread = [(100, 0, 0), (130, 300, 0), (160, 600, 0)]             # far apart
    assert bump_loops(spread) == 0
    slow = [(100, 0, 0), (180, 0, 0), (260, 0, 0)]                    # 160 steps
    assert bump_loops(slow) == 0
    assert bump_loops(burst + [(900, 500, 500)] + [(s + 1000, 0, 0) for s in (0, 20, 40)]) == 2
    assert bump_loops(burst[:2]) == 0


def test_the_world_logs_every_counted_bump():
    world = World("corridor", seed=0)
    info = world.observe()
    while not info.done and world.counters["bumps"] < 3:
        info = world.step(0.0)                    # straight into the first obstacle
    log = world.bump_log
    assert len(log) == world.counters["bumps"] == 3
    # the rear axle ~170 cm short of the first obstacle (x = 770..830): URF C reads < 60
    assert all(x == pytest.approx(604, abs=15) and y == pytest.approx(100, abs=5)
               for _, x, y in log)
    assert world.metrics().bump_loops == bump_loops(log)


def test_protocol_sensors_unless_the_scenario_has_its_own():
    p = Protocol()
    s = p.sensors("two_rooms")
    assert (s.noise_sigma, s.dropout) == (2.0, 0.02)
    own = load_scenario("two_rooms").with_changes(noise_sigma=5.0)
    assert own.sensors_given
    s = p.sensors(own)
    assert (s.noise_sigma, s.dropout) == (5.0, 0.0)
    with pytest.raises(MbaError, match="protocol starts = 0"):
        Protocol(starts=0)


def test_evaluation_starts_are_jittered_and_not_the_training_worlds():
    p = Protocol()
    world = p.world("open_place")
    sx, sy = world.scenario.start
    poses = []
    for j in range(5):
        world.reset(rng=p.start_rng(0, j))
        poses.append(world.pose)
    assert len({tuple(round(v, 6) for v in pose) for pose in poses}) == 5
    for x, y, heading in poses:
        assert abs(x - sx) <= 15 and abs(y - sy) <= 15 and abs(heading - 90) <= 8
    assert (sx, sy) not in {(x, y) for x, y, _ in poses}
    a = np.random.default_rng([0, 0]).random(4)           # training episode 0 of seed 0
    b = p.start_rng(0, 0).random(4)
    assert not np.allclose(a, b)


def test_a_cell_is_reproducible_and_runs_exploration_off():
    p = Protocol(starts=2)
    one, _ = evaluate_cell("arm", "open_place", 3, 2, p)
    two, _ = evaluate_cell("arm", "open_place", 3, 2, p)
    assert one == two
    assert [r["learning"] for r in one] == [True, True, False, False]
    assert [r["start"] for r in one] == [0, 1, 0, 1]
    row = aggregate(one)
    assert row["runs"] == 4 and 0 <= row["success"] <= 1
    lo, hi = row["ci95"]
    assert lo <= row["success"] <= hi


def test_explore_off_means_only_tie_noise(monkeypatch):
    """An evaluation run never asks the agent for exploration."""
    import sim.evaluate as ev
    seen = []
    real = ev.run_episode

    def spy(*args, **kwargs):
        seen.append(kwargs["explore"])
        return real(*args, **kwargs)

    monkeypatch.setattr(ev, "run_episode", spy)
    ck, _ = train_policy("arm", "open_place", 0, 1, Protocol())
    evaluate_agent(ck, "open_place", 0, Protocol(starts=2))
    assert seen == [False, False]


def test_every_start_begins_from_the_trained_state():
    p = Protocol(starts=1)
    ck, _ = train_policy("arm", "simple_workspace", 1, 2, p)
    first = evaluate_agent(ck, "simple_workspace", 1, p, learn=True)
    again = evaluate_agent(ck, "simple_workspace", 1, p, learn=True)
    assert first == again        # learning in the first did not leak into the second


def test_reference_records_both_learning_modes_alike():
    recs = evaluate_reference("open_place", 0, Protocol(starts=2))
    assert len(recs) == 4
    assert recs[0] == dict(recs[1], learning=True)


def test_fixed_grid_agent_trains_and_is_recorded_in_the_checkpoint():
    assert parse_decoder("grid:8") == 8 and parse_decoder("arm") is None
    with pytest.raises(MbaError, match="allowed: arm, grid:G"):
        parse_decoder("grid:x")
    with pytest.raises(MbaError, match="model backend only"):
        make_agent("amaranth", decoder="grid:4")
    ck, _ = train_policy("grid:4", "open_place", 0, 2, Protocol())
    assert ck.info["decoder"] == "grid:4"
    assert all(mc.shape.neurons == 16 for mc in make_agent("model", ck.config,
                                                           decoder="grid:4").module_configs)
    recs = evaluate_agent(ck, "open_place", 0, Protocol(starts=1), policy="grid:4")
    assert recs[0]["neurons"] == 5 * 16      # every region of every module, from the start


def test_bump_penalty_replaces_the_reward_of_a_bump():
    cfg = AgentConfig().with_senses(bump_penalty=1.0)
    agent = make_agent("model", cfg)
    wall = make_scenario(size=(1000, 400), walls=[[(300, 0), (300, 400)]], start=(100, 200),
                         heading=0.0, goal=(800, 200), max_steps=60)
    res = run_episode(agent, World(wall), record=True)
    bump_steps = [r for r in res.trace if r.learning_paused and not r.reversing]
    assert bump_steps, "goal seeking through a wall must bump"
    for r in bump_steps:
        for ms in r.modules.values():
            assert ms.reward == -1.0
    with pytest.raises(MbaError, match="bump_penalty"):
        AgentConfig().with_senses(bump_penalty=-1.0)


def test_corridor_obstacle_stands_in_the_way_as_at_location_a():
    """Fig. 8(b): an agent that does not swerve reads URF C below 60 cm at the first
    obstacle and backs up; a trained one passes both obstacles."""
    world = World("corridor", seed=0)
    info = world.observe()
    while not info.bumped:
        info = world.step(0.0)
    assert info.readings[2] < 60 and 550 < info.x < 650
    p = Protocol(starts=3)
    ck, _ = train_policy("arm", "corridor", 0, 20, p)
    recs = evaluate_agent(ck, "corridor", 0, p, learn=True)
    assert all(r["reached"] for r in recs)
    assert sum(r["bumps"] for r in recs) <= 2 * len(recs)


def test_simple_workspace_obstacle_stands_across_the_path():
    sc = load_scenario("simple_workspace")
    (box,) = sc.boxes
    (sx, sy), (gx, gy) = sc.start, sc.goal
    cx, cy = box.center
    x_line = sx + (gx - sx) * (cy - sy) / (gy - sy)
    # the straight start-goal line passes within a quarter of the box's width of its middle
    assert abs(x_line - cx) < box.size[0] / 4
    assert box.size[0] >= 3 * 45          # wider than the car by far
    assert math.isclose(box.angle, 0.0)


def test_mba_evaluate_writes_its_table_and_refuses_foreign_files(tmp_path, capsys):
    from sim import cli as mba_cli
    out = tmp_path / "ev"
    argv = ["evaluate", "--scenario", "open_place", "--episodes", "1", "--seeds", "1",
            "--starts", "2", "--out", str(out)]
    assert mba_cli.main(argv) == 0
    rows = (out / "runs.csv").read_text().splitlines()
    assert rows[0].startswith("policy,scenario,seed,start,") and len(rows) == 1 + 4
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert summary["learning_on"]["runs"] == 2 and summary["protocol"]["explore"] is False
    assert mba_cli.main(argv) == 0                      # its own output: replaced
    (out / "runs.csv").write_text("mine\n")
    capsys.readouterr()
    assert mba_cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "runs.csv" in err[0] and "--force" in err[0]
    assert (out / "runs.csv").read_text() == "mine\n"
    assert mba_cli.main([*argv[:-2], "--policy", "grid:0", "--out", str(tmp_path / "x")]) == 2
    assert "allowed: arm, grid:G" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_training_on_a_mix_plays_the_maps_in_turn_and_resumes_the_turn():
    from sim.train import train
    mix = ["open_place", "simple_workspace"]
    res = train(mix, 3, seed=2, max_steps=30)
    assert [h["scenario"] for h in res.history] == ["open_place", "simple_workspace",
                                                    "open_place"]
    from firmware.checkpoint import checkpoint_of
    more = train(mix, 1, checkpoint=checkpoint_of(res.agent, res.info), max_steps=30)
    assert more.history[0]["scenario"] == "simple_workspace" and more.history[0]["episode"] == 3
    with pytest.raises(MbaError, match="no scenario given"):
        train([], 1)
