"""Plane geometry of the world: obstacle outlines, overlap and clearance tests.

Every obstacle of the world is a convex polygon (in practice a rectangle): a box of
the scenario, one straight piece of a thick wall polyline, or one of the four slabs of
the outer boundary. The same outlines are given to pymunk (collisions) and to the ray
caster (range finders), so what the sensors see is exactly what the car hits.

All lengths in cm, angles in radians unless a name ends in ``_deg``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "box_corners",
    "wall_rectangles",
    "boundary_rectangles",
    "polygons_overlap",
    "point_in_polygon",
    "polygon_edges",
    "points_segments_distance",
]


def box_corners(center, size, angle_deg=0.0):
    """Corners of a rotated rectangle, counter-clockwise.

    Parameters
    ----------
    center : (float, float)
        Centre (cm).
    size : (float, float)
        Width along the box's own x axis and height along its y axis (cm).
    angle_deg : float
        Rotation of the box, degrees counter-clockwise.

    Returns
    -------
    numpy.ndarray
        Shape (4, 2), cm.
    """
    cx, cy = center
    hw, hh = size[0] / 2.0, size[1] / 2.0
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    local = ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))
    return np.array([(cx + c * px - s * py, cy + s * px + c * py) for px, py in local])


def wall_rectangles(points, thickness):
    """Split a thick wall polyline into rectangles, one per straight piece.

    Each piece is extended by half the thickness at a joint with its neighbour, so a
    right-angled corner is filled solid; the free ends of the polyline stop exactly at
    its end points (a door jamb is where the scenario says it is). A polyline whose
    last point equals its first is closed: every point is a joint.

    Parameters
    ----------
    points : sequence of (float, float)
        Polyline vertices (cm), at least two.
    thickness : float
        Wall thickness (cm), centred on the polyline.

    Returns
    -------
    list of numpy.ndarray
        One (4, 2) array of corners (counter-clockwise) per piece.
    """
    pts = [tuple(map(float, p)) for p in points]
    closed = len(pts) > 2 and pts[0] == pts[-1]
    n = len(pts) - 1
    half = thickness / 2.0
    rects = []
    for i in range(n):
        (x0, y0), (x1, y1) = pts[i], pts[i + 1]
        length = math.hypot(x1 - x0, y1 - y0)
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        nx, ny = -uy, ux
        e0 = half if (i > 0 or closed) else 0.0
        e1 = half if (i < n - 1 or closed) else 0.0
        ax, ay = x0 - ux * e0, y0 - uy * e0
        bx, by = x1 + ux * e1, y1 + uy * e1
        corners = np.array([
            (ax - nx * half, ay - ny * half),
            (bx - nx * half, by - ny * half),
            (bx + nx * half, by + ny * half),
            (ax + nx * half, ay + ny * half),
        ])
        rects.append(corners)
    return rects


def boundary_rectangles(size, thickness=50.0):
    """The outer boundary as four slabs just outside ``[0, W] x [0, H]``.

    Parameters
    ----------
    size : (float, float)
        World width and height (cm).
    thickness : float
        Slab thickness (cm); thick so that nothing can tunnel through.

    Returns
    -------
    list of numpy.ndarray
        Four (4, 2) corner arrays: bottom, right, top, left.
    """
    w, h = float(size[0]), float(size[1])
    t = float(thickness)
    boxes = [
        ((-t, -t), (w + t, 0.0)),
        ((w, -t), (w + t, h + t)),
        ((-t, h), (w + t, h + t)),
        ((-t, -t), (0.0, h + t)),
    ]
    return [np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]) for (x0, y0), (x1, y1) in boxes]


def polygon_edges(poly):
    """Edges of a polygon as an (n, 2, 2) array of (start, end) points."""
    poly = np.asarray(poly, dtype=float)
    return np.stack([poly, np.roll(poly, -1, axis=0)], axis=1)


def polygons_overlap(p, q, margin=0.0):
    """Whether two convex polygons overlap (separating-axis test).

    Parameters
    ----------
    p, q : array_like
        (n, 2) and (m, 2) vertices of convex polygons, either winding.
    margin : float
        Touching within this distance (cm) along an axis counts as overlap.

    Returns
    -------
    bool
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    for poly in (p, q):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
        lengths = np.hypot(normals[:, 0], normals[:, 1])
        normals = normals[lengths > 0] / lengths[lengths > 0, None]
        pp = p @ normals.T
        qq = q @ normals.T
        if np.any(pp.max(axis=0) < qq.min(axis=0) - margin) or np.any(
                qq.max(axis=0) < pp.min(axis=0) - margin):
            return False
    return True


def point_in_polygon(point, poly):
    """Whether a point lies inside (or on) a convex polygon of either winding."""
    poly = np.asarray(poly, dtype=float)
    x, y = point
    edges = np.roll(poly, -1, axis=0) - poly
    rel = np.array([x, y]) - poly
    cross = edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]
    return bool(np.all(cross >= 0) or np.all(cross <= 0))


def points_segments_distance(points, seg_a, seg_b):
    """Distance from every point to every segment.

    Parameters
    ----------
    points : numpy.ndarray
        Shape (..., 2), cm.
    seg_a, seg_b : numpy.ndarray
        Segment start and end points, shape (S, 2), cm.

    Returns
    -------
    numpy.ndarray
        Shape (..., S), cm.
    """
    p = points[..., None, :]
    e = seg_b - seg_a
    ee = np.einsum("ij,ij->i", e, e)
    ee = np.where(ee > 0, ee, 1.0)
    t = np.clip(np.einsum("...ij,ij->...i", p - seg_a, e) / ee, 0.0, 1.0)
    closest = seg_a + t[..., None] * e
    d = p - closest
    return np.sqrt(np.einsum("...ij,...ij->...i", d, d))
