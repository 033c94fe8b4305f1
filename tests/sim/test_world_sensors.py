"""Range finders: layout, beam geometry, range limits, noise, and the vectorised caster."""

import math

import numpy as np
import pytest

from sim.world import URF_LAYOUT, URF_NAMES, SensorParams, World, make_scenario
from sim.world.sensors import RayCaster

W = 3000.0  # a big empty world; the robot sits in the middle
CENTRE = (1500.0, 1500.0)


def mount_world(name, x, y, psi):
    (mx, my), _ = URF_LAYOUT[name]
    c, s = math.cos(psi), math.sin(psi)
    return x + c * mx - s * my, y + s * mx + c * my


def world_facing_wall(name, distance, extra_deg=0.0, **kw):
    """A world where URF ``name`` points at a wall ``distance`` cm away (face to mount).

    The car is turned so that the URF's axis is +x rotated by ``extra_deg``; the wall
    is vertical (its face perpendicular to +x)."""
    _, heading = URF_LAYOUT[name]
    psi_deg = -heading + extra_deg
    psi = math.radians(psi_deg)
    mx, _ = mount_world(name, CENTRE[0], CENTRE[1], psi)
    face = mx + distance
    sc = make_scenario(size=(W, W), walls=[[(face + 5.0, 200.0), (face + 5.0, 2800.0)]],
                       start=CENTRE, heading=psi_deg, goal=(100.0, 100.0), bump_mode="none")
    return World(sc, seed=0, **kw), distance


def test_layout_reads_fig6_as_notes_say():
    headings = {n: URF_LAYOUT[n][1] for n in URF_NAMES}
    # A..E over the front half, from left (A) to right (E), C straight ahead.
    assert headings["C"] == 0.0
    assert headings["A"] > headings["B"] > headings["C"] > headings["D"] > headings["E"]
    assert all(-90.0 <= headings[n] <= 90.0 for n in "ABCDE")
    # G straight back, H left rear, F right rear.
    assert abs(headings["G"]) == 180.0
    assert 90.0 < headings["H"] < 180.0 and -180.0 < headings["F"] < -90.0
    # Mounted on the body outline (x in [-10, 110], y in [-22.5, 22.5] from the rear axle).
    for name in URF_NAMES:
        (mx, my), _ = URF_LAYOUT[name]
        on_x = mx in (-10.0, 110.0)
        on_y = abs(my) == 22.5
        assert (on_x or on_y) and -10.0 <= mx <= 110.0 and abs(my) <= 22.5


@pytest.mark.parametrize("name", URF_NAMES)
@pytest.mark.parametrize("distance", [30.0, 60.0, 150.0, 400.0, 659.0])
def test_each_urf_reads_a_wall_at_known_distance(name, distance):
    world, d = world_facing_wall(name, distance)
    r = world.observe().urf[name]
    assert r == pytest.approx(d, abs=1e-6)


@pytest.mark.parametrize("name", URF_NAMES)
def test_beyond_range_reads_660(name):
    world, _ = world_facing_wall(name, 700.0)
    assert world.observe().urf[name] == 660.0


@pytest.mark.parametrize("extra", [5.0, 10.0, 20.0, 30.0, 45.0])
def test_oblique_wall_beam_reads_nearest_ray(extra):
    # The beam reports its shortest ray: d_perp / cos(smallest ray angle to the normal).
    world, d = world_facing_wall("C", 300.0, extra_deg=extra)
    offsets = SensorParams().ray_offsets_deg()
    best = min(abs(extra + o) for o in offsets)
    expected = d / math.cos(math.radians(best))
    assert world.observe().urf["C"] == pytest.approx(expected, rel=1e-9)
    # and never more than the central ray's distance (beam tolerance)
    assert world.observe().urf["C"] <= d / math.cos(math.radians(extra)) + 1e-9


def test_narrow_beam_single_ray_reads_the_axis():
    world, d = world_facing_wall("C", 300.0, extra_deg=10.0,
                                 sensors=SensorParams(n_rays=1, half_angle=0.0))
    assert world.observe().urf["C"] == pytest.approx(d / math.cos(math.radians(10.0)))


def brute_force(edges, origins, dirs):
    out = []
    for (ox, oy), (dx, dy) in zip(origins, dirs):
        best = math.inf
        for (px, py), (qx, qy) in edges:
            ex, ey = qx - px, qy - py
            den = dx * ey - dy * ex
            if den == 0:
                continue
            wx, wy = px - ox, py - oy
            t = (wx * ey - wy * ex) / den
            u = (wx * dy - wy * dx) / den
            if t > 0 and 0 <= u <= 1:
                best = min(best, t)
        out.append(best)
    return np.array(out)


def test_vectorised_caster_matches_brute_force():
    world = World.from_scenario("two_rooms", seed=0)
    caster = world.caster
    rng = np.random.default_rng(5)
    w, h = world.scenario.size
    checked = 0
    while checked < 40:
        x, y, psi = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(-math.pi, math.pi)
        if not world._pose_is_free(x, y, psi):
            continue
        c, s = math.cos(psi), math.sin(psi)
        rot = np.array([[c, -s], [s, c]])
        origins = caster.origins_local @ rot.T + [x, y]
        dirs = caster.dirs_local @ rot.T
        expected = brute_force(world.edges, origins, dirs)
        got = caster.cast_rays(x, y, psi)
        assert np.allclose(np.minimum(got, 1e6), np.minimum(expected, 1e6), rtol=0, atol=1e-7)
        checked += 1


def test_edge_culling_does_not_change_readings():
    world = World.from_scenario("two_rooms", seed=0)
    edges = []
    for poly in world.obstacles:
        for k in range(4):
            edges.append((poly[k], poly[(k + 1) % 4]))
    for poly in world.boundary:
        for k in range(4):
            edges.append((poly[k], poly[(k + 1) % 4]))
    full = RayCaster(np.array(edges), world.sensor_params)
    assert len(world.edges) < len(edges)
    rng = np.random.default_rng(1)
    for _ in range(200):
        x, y, psi = rng.uniform(0, 1250), rng.uniform(0, 1600), rng.uniform(-3.2, 3.2)
        if world._pose_is_free(x, y, psi):
            a = np.minimum(world.caster.cast(x, y, psi), 660)
            b = np.minimum(full.cast(x, y, psi), 660)
            assert np.allclose(a, b, atol=1e-9)


def test_noise_and_dropout_are_seeded():
    def readings(seed, **kw):
        world, _ = world_facing_wall("C", 300.0, sensors=SensorParams(**kw))
        world.reset(seed=seed)
        return np.array([world.step(0.0).readings for _ in range(50)])

    a = readings(1, noise_sigma=5.0, dropout=0.1)
    b = readings(1, noise_sigma=5.0, dropout=0.1)
    c = readings(2, noise_sigma=5.0, dropout=0.1)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    clean = readings(1)
    noisy = readings(1, noise_sigma=5.0)
    diff = (noisy - clean)[clean < 600]
    assert 3.0 < np.mean(np.abs(diff)) < 5.0  # E|N(0, 5)| = 3.99
    dropped = readings(3, dropout=0.5)
    frac = np.mean(dropped[clean < 600] == 660.0)
    assert 0.4 < frac < 0.6
    assert np.all((noisy >= 0) & (noisy <= 660))


def test_scenario_sensor_section_sets_noise():
    sc = make_scenario(noise_sigma=2.0, dropout=0.05)
    world = World(sc, seed=0)
    assert world.sensor_params.noise_sigma == 2.0
    assert world.sensor_params.dropout == 0.05
