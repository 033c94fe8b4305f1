"""Scenario generator: families of maps the agent has never seen.

Three families (:data:`FAMILIES`), each a function of one seed, each map a
:class:`~sim.world.scenario.Scenario` (task ``safety_ensurance``, start and goal far
apart) that ``mba scenarios --generate`` writes in the format users load:

``rooms``     a grid of 2 x 2 to 3 x 2 rooms, 550-750 cm each, joined by doors
              of 230-300 cm at random places in the walls between them (every room
              reachable: the doors of a random spanning tree, and sometimes one more);
              start in the bottom-left room, goal in the top-right one.
``corridors`` a maze of 380-440 cm corridors on a 4 x 3 to 5 x 3 grid of cells: a
              random spanning tree (depth first) opened between cells, so the
              corridors turn corners and end in dead ends, and in half the maps one
              extra opening (a loop); start and goal in opposite corner cells.
``clutter``   an open field of 1200-1600 x 1000-1400 cm with 6-12 boxes of random size
              (40-220 x 40-120 cm) and angle, none within :data:`START_CLEARANCE` of the start or
              :data:`GOAL_CLEARANCE` of the goal, none closer than 60 cm to another.

In every family the goal is at least :data:`GOAL_CLEARANCE` from any wall or box.

The geometry alone is not a proof that the car (240 cm turning circle, no planner)
gets through: :func:`sim.maps.generate_feasible` keeps a map only if the reference
policy drives it to the goal, and draws again otherwise. This module knows no
firmware: it only draws.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import WorldError
from .geometry import polygon_edges, points_segments_distance, polygons_overlap
from .scenario import DEFAULT_WALL_THICKNESS, Box, make_scenario

__all__ = ["FAMILIES", "FAMILY_IDS", "generate", "family_rng"]

#: The generator families, in the order of ``mba scenarios --generate``'s help.
FAMILIES = ("rooms", "corridors", "clutter")
#: Each family's first word of its seed sequence (so family A's seed 3 is not B's).
FAMILY_IDS = {"rooms": 0x524F4F4D, "corridors": 0x434F5252, "clutter": 0x434C5554}
#: Least distance (cm) from the goal to any wall or box: the range finders sit 110 cm
#: ahead of the rear axle (the point that must come within the goal's 40 cm) and a
#: bump is a reading below 60 cm, so a goal closer to an obstacle than about 170 cm
#: can only be reached by bumping.
GOAL_CLEARANCE = 180.0
#: Least distance (cm) from the start (the rear axle) to any box: the front URFs sit
#: 110 cm ahead, and the car needs room to turn away before its first reading.
START_CLEARANCE = 260.0


def clearance(point, polygons, size=None):
    """Distance (cm) from ``point`` to the nearest edge of ``polygons`` (and of the
    boundary of a world of ``size``, if given)."""
    x, y = point
    best = math.inf if size is None else min(x, y, size[0] - x, size[1] - y)
    pts = np.array([point], dtype=float)
    for poly in polygons:
        edges = np.array(polygon_edges(poly), dtype=float)
        best = min(best, float(points_segments_distance(pts, edges[:, 0], edges[:, 1]).min()))
    return best


def _u(rng, lo, hi):
    """A uniform draw rounded to 0.1 (cm or degrees): maps read well as TOML."""
    return round(float(rng.uniform(lo, hi)), 1)


def family_rng(family, seed, attempt=0):
    """The generator of map ``seed`` of ``family`` (``attempt``: the redraws)."""
    return np.random.default_rng([FAMILY_IDS[family], int(seed), int(attempt)])


def _spanning_tree(nx, ny, rng):
    """Edges ``((i, j), (i2, j2))`` of a random depth-first spanning tree of the grid."""
    seen = {(0, 0)}
    stack = [(0, 0)]
    edges = []
    while stack:
        i, j = stack[-1]
        nbrs = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < nx and 0 <= j + dj < ny and (i + di, j + dj) not in seen]
        if not nbrs:
            stack.pop()
            continue
        n = nbrs[int(rng.integers(len(nbrs)))]
        seen.add(n)
        edges.append(((i, j), n))
        stack.append(n)
    return edges


def _all_edges(nx, ny):
    out = []
    for i in range(nx):
        for j in range(ny):
            if i + 1 < nx:
                out.append(((i, j), (i + 1, j)))
            if j + 1 < ny:
                out.append(((i, j), (i, j + 1)))
    return out


def _boundary(edge, cw, ch):
    """The wall segment between the two cells of ``edge``: ``(x0, y0), (x1, y1)``."""
    (i, j), (i2, j2) = sorted(edge)
    if i2 == i + 1:          # vertical boundary at x = (i + 1) cw
        x = (i + 1) * cw
        return (x, j * ch), (x, (j + 1) * ch)
    y = (j + 1) * ch         # horizontal boundary at y = (j + 1) ch
    return (i * cw, y), ((i + 1) * cw, y)


def _grid_walls(nx, ny, cw, ch, open_edges, door, rng):
    """Walls on every inner boundary: closed where the edge is not open; where it is,
    none (``door`` None) or a wall with a door of width ``door()`` at a random place."""
    walls = []
    opened = {tuple(sorted(e)) for e in open_edges}
    for e in _all_edges(nx, ny):
        a, b = _boundary(e, cw, ch)
        if tuple(sorted(e)) not in opened:
            walls.append([a, b])
            continue
        if door is None:
            continue
        length = math.dist(a, b)
        w = door()
        margin = 40.0
        lo = margin + _u(rng, 0.0, max(0.0, length - w - 2 * margin))
        ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
        p0 = (round(a[0] + ux * lo, 1), round(a[1] + uy * lo, 1))
        p1 = (round(a[0] + ux * (lo + w), 1), round(a[1] + uy * (lo + w), 1))
        if lo > 1.0:
            walls.append([a, p0])
        if length - lo - w > 1.0:
            walls.append([p1, b])
    return walls


def _heading_to(cell, nxt):
    (i, j), (i2, j2) = cell, nxt
    return {(1, 0): 0.0, (-1, 0): 180.0, (0, 1): 90.0, (0, -1): -90.0}[(i2 - i, j2 - j)]


def rooms(seed, attempt=0):
    """A map of the ``rooms`` family (module docstring)."""
    rng = family_rng("rooms", seed, attempt)
    nx = int(rng.integers(2, 4))
    ny = 2
    cw = _u(rng, 550, 750)
    ch = _u(rng, 550, 750)
    tree = _spanning_tree(nx, ny, rng)
    extra = [e for e in _all_edges(nx, ny) if e not in tree and (e[1], e[0]) not in tree]
    if extra and rng.random() < 0.5:
        tree.append(extra[int(rng.integers(len(extra)))])
    walls = _grid_walls(nx, ny, cw, ch, tree, lambda: _u(rng, 230, 300), rng)
    start = (cw / 2 + _u(rng, -100, 100), ch / 2 + _u(rng, -100, 100))
    # the goal's room: GOAL_CLEARANCE from its walls (the generated walls' thickness
    # counted whole, to keep a margin)
    gx = cw / 2 - GOAL_CLEARANCE - DEFAULT_WALL_THICKNESS
    gy = ch / 2 - GOAL_CLEARANCE - DEFAULT_WALL_THICKNESS
    goal = ((nx - 0.5) * cw + _u(rng, -gx, gx), (ny - 0.5) * ch + _u(rng, -gy, gy))
    heading = _u(rng, -180, 180)
    return make_scenario(
        name=f"rooms_{seed}", description=f"generated: rooms family, seed {seed} "
        f"(draw {attempt}); {nx} x {ny} rooms of {cw:.0f} x {ch:.0f} cm joined by doors",
        size=(nx * cw, ny * ch), walls=walls, start=start, heading=heading, goal=goal,
        task="safety_ensurance", max_steps=4000, source=f"generated:rooms:{seed}")


def corridors(seed, attempt=0):
    """A map of the ``corridors`` family (module docstring)."""
    rng = family_rng("corridors", seed, attempt)
    nx = int(rng.integers(4, 6))
    ny = 3
    c = _u(rng, 380, 440)
    tree = _spanning_tree(nx, ny, rng)
    extra = [e for e in _all_edges(nx, ny) if e not in tree and (e[1], e[0]) not in tree]
    rng.shuffle(extra)
    tree += extra[:int(rng.integers(0, 2))]
    walls = _grid_walls(nx, ny, c, c, tree, None, rng)
    first = next(b if a == (0, 0) else a for a, b in tree if (0, 0) in (a, b))
    start = (c / 2, c / 2)
    goal = ((nx - 0.5) * c, (ny - 0.5) * c)
    return make_scenario(
        name=f"corridors_{seed}", description=f"generated: corridors family, seed {seed} "
        f"(draw {attempt}); a maze of {nx} x {ny} cells of {c:.0f} cm",
        size=(nx * c, ny * c), walls=walls, start=start,
        heading=_heading_to((0, 0), first), goal=goal, task="safety_ensurance",
        max_steps=4000, source=f"generated:corridors:{seed}")


def clutter(seed, attempt=0):
    """A map of the ``clutter`` family (module docstring)."""
    rng = family_rng("clutter", seed, attempt)
    w = _u(rng, 1200, 1600)
    h = _u(rng, 1000, 1400)
    start = (_u(rng, 100, 250), _u(rng, 100, 250))
    goal = (w - _u(rng, GOAL_CLEARANCE, 250), h - _u(rng, GOAL_CLEARANCE, 250))
    heading = round(math.degrees(math.atan2(goal[1] - start[1], goal[0] - start[0])), 1) + \
        _u(rng, -30, 30)
    n = int(rng.integers(6, 13))
    boxes, polys = [], []
    for _ in range(200):
        if len(boxes) == n:
            break
        b = Box((_u(rng, 0, w), _u(rng, 0, h)),
                (_u(rng, 40, 220), _u(rng, 40, 120)),
                _u(rng, 0, 180))
        corners = b.corners()
        if clearance(start, [corners]) < START_CLEARANCE or \
                clearance(goal, [corners]) < GOAL_CLEARANCE:
            continue
        if corners[:, 0].min() < 60 or corners[:, 1].min() < 60 or \
                corners[:, 0].max() > w - 60 or corners[:, 1].max() > h - 60:
            continue
        grown = Box(b.center, (b.size[0] + 120, b.size[1] + 120), b.angle).corners()
        if any(polygons_overlap(grown, p) for p in polys):
            continue
        boxes.append(b)
        polys.append(corners)
    return make_scenario(
        name=f"clutter_{seed}", description=f"generated: clutter family, seed {seed} "
        f"(draw {attempt}); {len(boxes)} boxes in {w:.0f} x {h:.0f} cm",
        size=(w, h), boxes=boxes, start=start, heading=heading, goal=goal,
        task="safety_ensurance", max_steps=4000, source=f"generated:clutter:{seed}")


_MAKERS = {"rooms": rooms, "corridors": corridors, "clutter": clutter}


def generate(family, seed, attempt=0):
    """Map ``seed`` of ``family`` (draw ``attempt``), unchecked."""
    if family not in _MAKERS:
        raise WorldError(f"unknown scenario family {family!r}; allowed: {', '.join(FAMILIES)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise WorldError(f"generator seed {seed!r} is not allowed; allowed: an integer >= 0")
    return _MAKERS[family](seed, attempt)
