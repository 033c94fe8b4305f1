"""The world's API, kinematics (eq. 14, bicycle model), conventions and determinism."""

import math

import numpy as np
import pytest

from sim.world import RobotParams, StepInfo, World, make_scenario
from sim.world.robot import steer

OPEN = dict(size=(4000.0, 4000.0), start=(2000.0, 2000.0), goal=(100.0, 100.0),
            bump_mode="none", max_steps=5000)


def test_steer_is_eq14():
    p = RobotParams()
    assert steer(0.0, 1.0, p) == 5.0
    assert steer(0.0, -1.0, p) == -5.0
    assert steer(10.0, 0.5, p) == 12.5
    assert steer(38.0, 1.0, p) == 40.0
    assert steer(-38.0, -1.0, p) == -40.0
    assert steer(0.0, 7.0, p) == 5.0  # y clipped to [-1, 1]


def test_straight_drive_moves_one_step_length_per_cycle():
    world = World(make_scenario(heading=30.0, **OPEN))
    info = world.reset()
    for _ in range(10):
        info = world.step(0.0)
    d = 10 * RobotParams().step_length  # 60 cm at 40 cm/s and 0.15 s
    assert info.x == pytest.approx(2000.0 + d * math.cos(math.radians(30)), abs=1e-6)
    assert info.y == pytest.approx(2000.0 + d * math.sin(math.radians(30)), abs=1e-6)
    assert info.heading == pytest.approx(30.0, abs=1e-9)
    assert world.counters["path_length"] == pytest.approx(d, abs=1e-6)


@pytest.mark.parametrize("y", [1.0, -1.0])
def test_full_lock_turns_on_the_bicycle_circle(y):
    p = RobotParams()
    world = World(make_scenario(heading=90.0, **OPEN))
    info = world.reset()
    for _ in range(8):  # 8 x 5 degrees: full lock
        info = world.step(y)
    assert info.phi == 40.0 * y
    h0 = info.heading
    n = 40
    for _ in range(n):
        info = world.step(y)
    rate = p.step_length / p.min_turn_radius  # rad per step on a circle of R = L / tan(40)
    dh = (info.heading - h0 + 180.0) % 360.0 - 180.0
    # phi > 0 = steer right = heading decreases (clockwise)
    assert dh == pytest.approx(-y * math.degrees(rate) * n, rel=1e-6)
    assert p.min_turn_radius == pytest.approx(100.0 / math.tan(math.radians(40.0)))


def test_wheel_angle_saturates_and_is_reported():
    world = World(make_scenario(**OPEN))
    world.reset()
    phis = [world.step(1.0).phi for _ in range(12)]
    assert phis[:8] == [5.0 * k for k in range(1, 9)]
    assert phis[8:] == [40.0] * 4


@pytest.mark.parametrize("goal,alpha", [((2000, 3000), 0.0), ((1000, 2000), 90.0),
                                        ((3000, 2000), -90.0), ((2000, 1000), 180.0),
                                        ((1000, 3000), 45.0), ((3000, 1000), -135.0)])
def test_goal_angle_positive_on_the_left(goal, alpha):
    # heading north: west is on the left
    sc = make_scenario(size=(4000, 4000), start=(2000, 2000), heading=90.0, goal=goal)
    info = World(sc).observe()
    assert info.alpha == pytest.approx(alpha, abs=1e-9)
    assert info.goal_distance == pytest.approx(math.hypot(goal[0] - 2000, goal[1] - 2000))


def test_stepinfo_fields_and_reset():
    world = World.from_scenario("open_place", seed=3)
    info = world.reset()
    assert isinstance(info, StepInfo)
    assert info.step == 0 and not info.done and not info.bumped
    assert info.readings.shape == (8,) and info.readings.dtype == np.float64
    assert set(info.urf) == set("ABCDEFGH")
    assert (info.x, info.y, info.heading) == (700.0, 100.0, 90.0)
    assert world.observe() is info
    info = world.step(0.3)
    assert info.step == 1 and info.phi == pytest.approx(1.5)
    assert world.observe() is info
    d = info.as_dict()
    assert d["readings"]["C"] == info.readings[2]
    world.reset()
    assert world.steps == 0 and world.phi == 0.0 and len(world.trajectory) == 1


def test_reaching_goal_ends_the_run_and_step_after_done_raises():
    world = World.from_scenario("open_place", seed=0)
    info = world.observe()
    while not info.done:  # oracle of goal seeking: the wheel at the goal
        info = world.step(-np.sign(info.alpha + info.phi))
    assert info.reached_goal and info.goal_distance <= 40.0 and not info.truncated
    assert world.steps < 150
    with pytest.raises(RuntimeError):
        world.step(0.0)


def test_max_steps_truncates():
    world = World.from_scenario("open_place", max_steps=7)
    for _ in range(7):
        info = world.step(1.0)
    assert info.done and info.truncated and not info.reached_goal


def test_nan_steering_rejected():
    world = World.from_scenario("open_place")
    with pytest.raises(ValueError):
        world.step(float("nan"))


def run(world, seed, n=400):
    rng = np.random.default_rng(99)
    ys = rng.uniform(-1, 1, n)
    out = [world.reset(seed=seed)]
    for y in ys:
        if out[-1].done:
            break
        out.append(world.step(y))
    return out


def test_same_seed_same_run_different_seed_different_run():
    kw = dict(start_jitter=(20.0, 10.0))
    sc = make_scenario(size=(1200, 1200), start=(200, 200), heading=45.0, goal=(1000, 1000),
                       boxes=[{"center": (600, 600), "size": (200, 100)}], noise_sigma=4.0,
                       dropout=0.05)
    a = run(World(sc, seed=0, **kw), 11)
    b = run(World(sc, seed=123, **kw), 11)  # reset(seed=11) re-seeds both
    c = run(World(sc, **kw), 12)
    assert len(a) == len(b)
    for p, q in zip(a, b):
        assert p.as_dict() == q.as_dict()
    assert a[0].as_dict() != c[0].as_dict()


def test_start_jitter_stays_free_and_bounded():
    world = World.from_scenario("simple_workspace", start_jitter=(15.0, 8.0))
    for seed in range(30):
        info = world.reset(seed=seed)
        assert abs(info.x - 400) <= 15 and abs(info.y - 50) <= 15
        assert abs(info.heading - 90) <= 8
        assert world._pose_is_free(info.x, info.y, math.radians(info.heading))


def test_bad_bump_mode_is_a_world_error():
    from sim.world.errors import WorldError

    with pytest.raises(WorldError, match="allowed: backward, rewind, none"):
        World.from_scenario("open_place", bump_mode="teleport")


def test_metrics_of_a_straight_run():
    sc = make_scenario(size=(2000, 600), start=(100, 300), heading=0.0, goal=(1900, 300),
                       walls=[[(0, 400), (2000, 400)]], bump_mode="none")
    world = World(sc)
    for _ in range(50):
        world.step(0.0)
    m = world.metrics()
    assert m.steps == 50 and m.bumps == 0 and not m.reached_goal
    assert m.path_length == pytest.approx(300.0)
    # car's left side at y = 322.5, wall face at y = 395: clearance 72.5 cm
    assert m.min_clearance == pytest.approx(72.5, abs=1e-6)
    assert m.final_goal_distance == pytest.approx(1900 - 400)
    assert m.time == pytest.approx(50 * 0.15)
    assert "reached_goal=False" in m.summary()
    assert m.as_dict()["steps"] == 50
