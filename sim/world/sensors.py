"""The eight ultrasonic range finders (URFs) A..H and a vectorised ray caster.

Layout (the paper's Fig. 6 is lost; this is the reading of docs/paper.md, R35): eight
URFs 45 degrees apart around the car. A..E cover the front half, A pointing straight
left, C straight ahead, E straight right; F, G, H cover the rear, G straight back, H
rear-left, F rear-right. Mounting points are on the body outline, in the vehicle frame
whose origin is the midpoint of the rear axle, x forward, y to the left (cm).

Each URF is a beam of ``n_rays`` rays spread evenly over +-``half_angle`` degrees
around its heading; it reports the shortest ray (the first echo). Nothing within
``r_max`` (660 cm) reads ``r_max``; readings below ``r_min`` (60 cm) are reported as
they are and count as the bump zone. Optional Gaussian noise and dropout (a dropped
echo reads ``r_max``), drawn from the world's seeded generator.

The ray caster intersects all rays with the static obstacle edges in one matrix-vector
product (everything about a ray/edge pair is bilinear in the pose), then a handful of
elementwise numpy operations; see :class:`RayCaster`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["URF_NAMES", "URF_LAYOUT", "FRONT_URFS", "SensorParams", "RayCaster"]

#: Range finder names, in the order of every readings array.
URF_NAMES = ("A", "B", "C", "D", "E", "F", "G", "H")

#: name -> ((x, y) mounting point in cm, vehicle frame from the rear-axle midpoint,
#: x forward, y left; heading in degrees, 0 = straight ahead, > 0 = to the left).
#: The body spans x in [-10, 110], y in [-22.5, 22.5].
URF_LAYOUT = {
    "A": ((90.0, 22.5), 90.0),     # left side, near the front, pointing left
    "B": ((110.0, 22.5), 45.0),    # front-left corner, diagonal
    "C": ((110.0, 0.0), 0.0),      # middle of the front bumper, straight ahead
    "D": ((110.0, -22.5), -45.0),  # front-right corner, diagonal
    "E": ((90.0, -22.5), -90.0),   # right side, near the front, pointing right
    "F": ((-10.0, -22.5), -135.0),  # rear-right corner
    "G": ((-10.0, 0.0), 180.0),    # middle of the rear bumper, straight back
    "H": ((-10.0, 22.5), 135.0),   # rear-left corner
}

#: Indices of the front URFs that define a bump and the backward model's exit test.
FRONT_URFS = (1, 2, 3)  # B, C, D
REAR_URF = 6  # G


@dataclass(frozen=True)
class SensorParams:
    """Range-finder model.

    Attributes
    ----------
    n_rays : int
        Rays per beam (>= 1).
    half_angle : float
        Half-width of each beam, degrees.
    r_min : float
        Lower end of the reliable range (cm); below it is the bump zone.
    r_max : float
        Maximum range (cm); no echo within it reads ``r_max``.
    noise_sigma : float
        Standard deviation of additive Gaussian noise (cm); 0 = exact.
    dropout : float
        Probability that a reading is lost and reads ``r_max``; 0 = never.
    """

    n_rays: int = 5
    half_angle: float = 15.0
    r_min: float = 60.0
    r_max: float = 660.0
    noise_sigma: float = 0.0
    dropout: float = 0.0

    def ray_offsets_deg(self):
        """Ray directions relative to the URF heading, degrees."""
        if self.n_rays == 1:
            return np.zeros(1)
        return np.linspace(-self.half_angle, self.half_angle, self.n_rays)


def _ray_table(params: SensorParams):
    """Local origins (R, 2) and unit directions (R, 2) of all rays, sensor-major."""
    offsets = params.ray_offsets_deg()
    origins, dirs = [], []
    for name in URF_NAMES:
        (mx, my), heading = URF_LAYOUT[name]
        for off in offsets:
            a = math.radians(heading + off)
            origins.append((mx, my))
            dirs.append((math.cos(a), math.sin(a)))
    return np.array(origins), np.array(dirs)


class RayCaster:
    """Casts every ray of every URF against fixed line segments.

    For a ray ``o + t d`` and an edge ``p + u e`` the hit parameters are
    ``t = cross(p - o, e) / cross(d, e)`` and ``u = cross(p - o, d) / cross(d, e)``;
    a ray hits when ``t > 0`` and ``0 <= u <= 1``. With the pose ``(x, y, psi)``,
    ``c = cos psi``, ``s = sin psi``, each of the three cross products is a linear
    function of ``q = (c, s, x c, x s, y c, y s, x, y, 1)``, so all of them for all
    ray/edge pairs are one product ``q @ H`` with ``H`` precomputed here.

    Parameters
    ----------
    edges : numpy.ndarray
        Shape (S, 2, 2): start and end point of each edge, cm.
    params : SensorParams
        Beam geometry.
    """

    def __init__(self, edges, params: SensorParams):
        edges = np.asarray(edges, dtype=float).reshape(-1, 2, 2)
        self.params = params
        self.n_sensors = len(URF_NAMES)
        self.n_rays = params.n_rays
        origins, dirs = _ray_table(params)
        self.origins_local = origins
        self.dirs_local = dirs
        r = len(origins)
        s = len(edges)
        self.n_edges = s
        if s == 0:  # nothing to see; keep one edge far away so shapes stay valid
            edges = np.array([[[1e9, 1e9], [1e9 + 1, 1e9]]])
            s = 1
        p = edges[:, 0, :]
        e = edges[:, 1, :] - edges[:, 0, :]
        mx, my = origins[:, 0][:, None], origins[:, 1][:, None]
        lx, ly = dirs[:, 0][:, None], dirs[:, 1][:, None]
        px, py = p[:, 0][None, :], p[:, 1][None, :]
        ex, ey = e[:, 0][None, :], e[:, 1][None, :]
        zero = np.zeros((r, s))
        one = np.ones((r, s))
        # Coefficients of q = (c, s, xc, xs, yc, ys, x, y, 1), each (R, S).
        den = [lx * ey - ly * ex, -(lx * ex + ly * ey), zero, zero, zero, zero, zero, zero, zero]
        tn = [-(mx * ey - my * ex), mx * ex + my * ey, zero, zero, zero, zero,
              -ey * one, ex * one, (px * ey - py * ex) * one]
        sn = [px * ly - py * lx, px * lx + py * ly, -ly * one, -lx * one, lx * one, -ly * one,
              zero, zero, -(mx * ly - my * lx) * one]
        h = np.empty((9, 3, r, s))
        for b in range(9):
            h[b, 0] = den[b]
            h[b, 1] = tn[b]
            h[b, 2] = sn[b]
        self._h = np.ascontiguousarray(h.reshape(9, 3 * r * s))
        self._q = np.empty(9)
        self._m = np.empty(3 * r * s)
        self._t = np.empty((r, s))
        self._u = np.empty((r, s))
        self._shape = (r, s)
        #: How far behind a transducer (cm) a face still counts as hit (reads 0).
        self.inside_margin = 3.0

    def cast_rays(self, x, y, psi):
        """Distance along every ray to the first edge it hits.

        Parameters
        ----------
        x, y : float
            Rear-axle midpoint (cm).
        psi : float
            Heading (radians, counter-clockwise from +x).

        Returns
        -------
        numpy.ndarray
            Shape (8 * n_rays,), cm, sensor-major; ``inf`` where a ray hits nothing,
            slightly negative where the transducer is pushed into an obstacle. A new
            array.
        """
        c = math.cos(psi)
        s = math.sin(psi)
        q = self._q
        q[0] = c
        q[1] = s
        q[2] = x * c
        q[3] = x * s
        q[4] = y * c
        q[5] = y * s
        q[6] = x
        q[7] = y
        q[8] = 1.0
        m = np.dot(q, self._h, out=self._m)
        r, n = self._shape
        den, tn, sn = m.reshape(3, r, n)
        # A ray parallel to an edge gives den == 0 exactly (axis-aligned walls at
        # heading 0): a tiny offset turns that into a huge t or u instead of a
        # division warning; no real denominator is anywhere near 1e-30.
        den += 1e-30
        t = np.divide(tn, den, out=self._t)
        u = np.divide(sn, den, out=self._u)
        # Behind the transducer: a miss - except within ``inside_margin``, which is a
        # face the transducer has been pushed through (pymunk's contact slop and the
        # transient overlap of a collision); that reads 0 after clipping.
        np.copyto(u, 2.0, where=t <= -self.inside_margin)
        np.subtract(u, 0.5, out=u)
        np.abs(u, out=u)
        np.copyto(t, np.inf, where=u > 0.5)  # off the edge: a miss
        return t.min(axis=1)

    def cast(self, x, y, psi):
        """True distance seen by each URF (shortest ray of its beam), cm.

        Returns
        -------
        numpy.ndarray
            Shape (8,), a new array; ``inf`` where no ray of the beam hits anything.
        """
        r = self.cast_rays(x, y, psi).reshape(self.n_sensors, self.n_rays).min(axis=1)
        return np.maximum(r, 0.0, out=r)

    def ray_segments(self, x, y, psi, lengths):
        """World-frame start and end points of each ray, for drawing.

        Parameters
        ----------
        x, y, psi : float
            Pose (cm, cm, radians).
        lengths : array_like
            Length of each ray (cm), shape (8 * n_rays,).

        Returns
        -------
        numpy.ndarray
            Shape (8 * n_rays, 2, 2).
        """
        c, s = math.cos(psi), math.sin(psi)
        rot = np.array([[c, -s], [s, c]])
        o = self.origins_local @ rot.T + np.array([x, y])
        d = self.dirs_local @ rot.T
        end = o + d * np.asarray(lengths, dtype=float)[:, None]
        return np.stack([o, end], axis=1)
