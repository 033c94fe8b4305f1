"""Collisions (pymunk), bump detection, the backward model and the rewind."""

import numpy as np
import pytest

from sim.world import SensorParams, World, make_scenario
from sim.world.world import KIND_BUMP, KIND_PLACED, KIND_REVERSE

WALL_FACE = 595.0  # a 10 cm wall centred on x = 600


def wall_ahead(bump_mode="none", start_x=300.0, rear_wall=None, **kw):
    walls = [[(600, 0), (600, 400)]]
    if rear_wall is not None:
        walls.append([(rear_wall, 0), (rear_wall, 400)])
    sc = make_scenario(size=(1000, 400), walls=walls, start=(start_x, 200), heading=0.0,
                       goal=(900, 300), bump_mode=bump_mode, max_steps=2000)
    return World(sc, seed=0, **kw)


def drive_until(world, cond, y=0.0, limit=500):
    info = world.observe()
    for _ in range(limit):
        info = world.step(y)
        if cond(info):
            return info
    raise AssertionError("condition never met")


def test_pymunk_stops_the_car_at_a_wall_and_counts_the_collision():
    world = wall_ahead("none")
    deepest = 0.0
    infos = []
    for _ in range(120):
        infos.append(world.step(0.0))
        deepest = max(deepest, world.footprint()[:, 0].max() - WALL_FACE)
    assert deepest < 1.5  # cm of overlap at most (pymunk slop and the first contact)
    assert world.footprint()[:, 0].max() == pytest.approx(WALL_FACE, abs=0.2)
    assert world.counters["collisions"] >= 1
    assert infos[-1].collided and infos[-1].bumped
    # "none" counts a bump once per episode of contact, not once per step
    assert world.counters["bumps"] == 1
    m = world.metrics()
    assert m.collisions >= 1 and m.min_clearance == 0.0


def test_oblique_contact_slides_along_the_wall():
    sc = make_scenario(size=(1000, 1000), walls=[[(600, 0), (600, 1000)]], start=(300, 300),
                       heading=30.0, goal=(900, 900), bump_mode="none")
    world = World(sc)
    for _ in range(150):
        world.step(0.0)
        assert world.footprint()[:, 0].max() < WALL_FACE + 1.5
    x, y, _ = world.pose
    assert y > 450  # it moved on along the wall instead of sticking in it


def test_front_urf_below_60_is_a_bump():
    world = wall_ahead("none")
    info = drive_until(world, lambda i: i.bumped)
    assert min(info.readings[1:4]) < 60.0
    assert not info.collided  # seen before touching
    assert world.footprint()[:, 0].max() < WALL_FACE


def test_contact_alone_is_a_bump_and_can_be_switched_off():
    blind = SensorParams(r_min=-1.0)  # no reading is ever in the bump zone
    world = wall_ahead("backward", sensors=blind)
    info = drive_until(world, lambda i: i.bumped)
    assert info.collided and info.learning_paused
    assert world.counters["collisions"] == 1
    # pressed against the wall in front: reversing away is not "a contact behind"
    n = 0
    while world.observe().learning_paused:
        world.step(0.0)
        n += 1
    assert n > world.min_backup_steps
    assert min(world.observe().readings[1:4]) > 100.0
    world = wall_ahead("backward", sensors=blind, contact_bumps=False)
    for _ in range(100):
        info = world.step(0.0)
        assert not info.bumped
    assert info.collided and world.counters["bumps"] == 0


def test_backward_model_pauses_learning_reverses_straight_and_exits_when_clear():
    world = wall_ahead("backward")
    bump = drive_until(world, lambda i: i.bumped)
    assert bump.learning_paused and not bump.reversing and not bump.rewound
    x0, _, h0 = world.pose
    reversing = []
    info = bump
    while info.learning_paused:
        info = world.step(1.0)  # ignored while reversing
        reversing.append(info)
        assert info.reversing and info.phi == 0.0
        assert info.heading == pytest.approx(h0, abs=1e-9)
    n = len(reversing)
    assert n >= world.min_backup_steps
    assert info.x == pytest.approx(x0 - n * 6.0, abs=1e-6)  # straight back, 6 cm per step
    assert min(info.readings[1:4]) > 100.0  # exit test: B..D all clear
    assert all(min(i.readings[1:4]) <= 100.0 for i in reversing[:-1]) or n == world.min_backup_steps
    c = world.counters
    assert c["bumps"] == 1 and c["backward_episodes"] == 1 and c["backward_steps"] == n
    after = world.step(1.0)  # the forward model again: y counts
    assert not after.reversing and after.phi == 5.0
    kinds = world.trajectory_kinds
    assert (kinds == KIND_BUMP).sum() == 1 and (kinds == KIND_REVERSE).sum() == n


def test_backward_model_reverses_at_least_the_minimum():
    world = wall_ahead("backward", backup_clear=0.0)  # "clear" at once: only the minimum
    drive_until(world, lambda i: i.bumped)
    n = 0
    while world.observe().learning_paused:
        world.step(0.0)
        n += 1
    assert n == world.min_backup_steps == 10


def test_backward_model_stops_when_g_sees_a_wall_behind():
    # nose at 530 (C reads 65), rear bumper at 410, rear wall face at 335 (G reads 75)
    world = wall_ahead("backward", start_x=420.0, rear_wall=330.0)
    assert world.observe().urf["G"] == pytest.approx(75.0)
    bump = world.step(0.0)
    assert bump.bumped
    n = 0
    info = bump
    while info.learning_paused:
        info = world.step(0.0)
        n += 1
    assert info.urf["G"] < 60.0
    assert n < world.min_backup_steps  # G < 60 ends it early
    assert min(info.readings[1:4]) < 100.0


def test_backward_model_stops_on_a_contact_behind():
    # G blind (r_min < 0): only the rear contact with the wall behind can stop it early
    world = wall_ahead("backward", start_x=420.0, rear_wall=330.0, backup_clear=1e9,
                       sensors=SensorParams(r_min=-1.0))
    info = drive_until(world, lambda i: i.bumped)  # by contact with the wall ahead
    n = 0
    while info.learning_paused:
        info = world.step(0.0)
        n += 1
    assert info.collided
    assert world.footprint()[:, 0].min() == pytest.approx(335.0, abs=2.0)  # at the rear wall
    assert n < world.max_backup_steps


def test_backward_model_gives_up_after_the_maximum():
    world = wall_ahead("backward", backup_clear=1e9, max_backup_steps=12)
    drive_until(world, lambda i: i.bumped)
    n = 0
    while world.observe().learning_paused:
        world.step(0.0)
        n += 1
    assert n == 12


def test_rewind_goes_back_100_cycles_on_the_path_and_restarts_learning():
    sc = make_scenario(size=(1600, 400), walls=[[(1400, 0), (1400, 400)]], start=(100, 200),
                       heading=0.0, goal=(1550, 300), bump_mode="rewind", max_steps=2000)
    world = World(sc)
    xs = [world.observe().x]
    info = world.observe()
    while not info.bumped:
        info = world.step(0.0)
        xs.append(info.x)
    k = info.step
    assert info.rewound and not info.learning_paused and not info.reversing
    assert info.x == pytest.approx(xs[k - 100], abs=1e-6)  # pose of 100 cycles ago
    assert min(info.readings[1:4]) > 60.0
    c = world.counters
    assert c["bumps"] == 1 and c["rewinds"] == 1 and c["backward_steps"] == 0
    assert world.trajectory_kinds[-1] == KIND_PLACED
    # driving on bumps again after 100 more cycles and goes back to the same place
    info2 = drive_until(world, lambda i: i.bumped)
    assert info2.step == k + 100 and info2.rewound
    assert info2.x == pytest.approx(info.x, abs=1e-6)
    assert world.counters["rewinds"] == 2


def test_rewind_restores_the_wheel_angle_and_early_bumps_go_to_the_start():
    sc = make_scenario(size=(1000, 400), walls=[[(400, 0), (400, 400)]], start=(100, 200),
                       heading=0.0, goal=(900, 300), bump_mode="rewind")
    world = World(sc)
    info = drive_until(world, lambda i: i.bumped, y=0.0)
    assert info.step < 100 and info.rewound
    assert (info.x, info.y, info.heading, info.phi) == (100.0, 200.0, 0.0, 0.0)


def test_bump_counts_reach_the_metrics():
    world = wall_ahead("backward")
    drive_until(world, lambda i: i.bumped)
    m = world.metrics()
    assert m.bumps == 1 and m.backward_episodes == 1 and m.rewinds == 0
    assert np.isfinite(m.min_clearance) and m.min_clearance > 0.0


def overlap_depth(world):
    """How deep the body and the obstacles overlap (cm), corners checked both ways."""
    from sim.world.geometry import point_in_polygon, points_segments_distance, polygon_edges

    body = world.footprint()
    w, h = world.scenario.size
    depth = max(0.0, -body[:, 0].min(), -body[:, 1].min(), body[:, 0].max() - w,
                body[:, 1].max() - h)
    body_edges = polygon_edges(body)
    for poly in world.obstacles:
        edges = polygon_edges(poly)
        for a, b_edges, corners in ((body, edges, body), (poly, body_edges, poly)):
            for c in corners:
                inside = point_in_polygon(c, poly) if a is body else point_in_polygon(c, body)
                if inside:
                    d = points_segments_distance(c[None], b_edges[:, 0], b_edges[:, 1]).min()
                    depth = max(depth, float(d))
    return depth


@pytest.mark.parametrize("name", ["two_rooms", "corridor"])
def test_random_driving_never_goes_through_walls(name):
    # bump mode "none": the car keeps pushing into walls, steering at random
    world = World.from_scenario(name, seed=1, bump_mode="none", max_steps=100_000)
    rng = np.random.default_rng(2)
    info = world.observe()
    y = 0.0
    worst = 0.0
    touching = 0
    for _ in range(3000):
        if rng.random() < 0.1:
            y = float(rng.choice([-1.0, 0.0, 1.0]))
        if info.done:
            info = world.reset()
        info = world.step(y)
        if info.collided:
            touching += 1
            worst = max(worst, overlap_depth(world))
    assert touching > 50
    assert worst < 3.0  # a corner at full lock moves ~3 cm per substep


def test_backup_steer_turns_the_front_away_from_the_near_side():
    from sim.world.errors import WorldError
    # a wall across the way, the car heading 10 degrees left of square: D (front-right)
    # meets the wall more squarely and reads nearer than B, so the near side is the right
    sc = make_scenario(size=(1000, 1000), walls=[[(500, 0), (500, 1000)]], start=(300, 500),
                       heading=10.0, goal=(800, 500), max_steps=200)
    headings = {}
    for steer in (0.0, 30.0):
        world = World(sc, backup_steer=steer)
        info = world.observe()
        while not info.bumped:
            info = world.step(0.0)
        before = world.pose[2]
        while world.observe().learning_paused or world.backing:
            world.step(0.0)
        headings[steer] = world.pose[2] - before
    assert headings[0.0] == pytest.approx(0.0, abs=1e-6)   # the paper's straight reverse
    assert headings[30.0] > 5.0                            # the front swung left (away)
    with pytest.raises(WorldError, match="backup_steer 50.0 is out of range"):
        World(sc, backup_steer=50.0)
