"""Run metrics: success, steps, bumps, path length, clearance, final goal distance."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .geometry import points_segments_distance
from .robot import footprint_local

__all__ = ["RunMetrics", "run_metrics", "min_clearance", "bump_loops", "LOOP_BUMPS",
           "LOOP_STEPS", "LOOP_RADIUS"]

#: A bump loop: at least LOOP_BUMPS consecutive bumps within LOOP_STEPS control cycles,
#: all inside one circle of LOOP_RADIUS cm round their mean position (a "100 cm circle":
#: its diameter is 100 cm).
LOOP_BUMPS = 3
LOOP_STEPS = 100
LOOP_RADIUS = 50.0


@dataclass(frozen=True)
class RunMetrics:
    """Summary of one run.

    Attributes
    ----------
    scenario : str
        Scenario name.
    reached_goal : bool
    steps : int
        Control cycles run.
    time : float
        Simulated time (s).
    bumps : int
        Bump events (front URF B..D < 60 cm, or a forward contact).
    rewinds : int
        Rewinds (bump mode ``rewind``).
    backward_episodes, backward_steps : int
        Backward-model episodes and the cycles spent reversing (mode ``backward``).
    collisions : int
        pymunk contacts begun between the body and a wall or box.
    path_length : float
        Distance driven by the rear-axle midpoint (cm), forward and back; rewind
        jumps are not driven and not counted.
    min_clearance : float
        Smallest gap between the body outline and any wall, box or the boundary over
        the run (cm); 0 if they touched.
    final_goal_distance : float
        Rear-axle midpoint to the goal at the end (cm).
    bump_loops : int
        Bump loops (:func:`bump_loops`): the car backing up and driving into the same
        place again and again.
    """

    scenario: str
    reached_goal: bool
    steps: int
    time: float
    bumps: int
    rewinds: int
    backward_episodes: int
    backward_steps: int
    collisions: int
    path_length: float
    min_clearance: float
    final_goal_distance: float
    bump_loops: int = 0

    def as_dict(self):
        """Plain dict, for JSON."""
        return asdict(self)

    def summary(self):
        """One line, e.g. for the command line."""
        return (f"{self.scenario}: reached_goal={self.reached_goal} steps={self.steps} "
                f"bumps={self.bumps} rewinds={self.rewinds} "
                f"backward_steps={self.backward_steps} collisions={self.collisions} "
                f"path_length={self.path_length:.0f}cm min_clearance={self.min_clearance:.1f}cm "
                f"final_goal_distance={self.final_goal_distance:.0f}cm "
                f"bump_loops={self.bump_loops}")


def bump_loops(bumps, *, count=LOOP_BUMPS, steps=LOOP_STEPS, radius=LOOP_RADIUS):
    """How many bump loops a run's bumps hold.

    A loop is a maximal run of consecutive bumps in which every ``count`` consecutive
    ones happen within ``steps`` control cycles and lie within ``radius`` cm of their
    mean position; each such run counts once, however long it lasts.

    Parameters
    ----------
    bumps : sequence of (step, x, y)
        In order (:attr:`sim.world.world.World.bump_log`).

    Returns
    -------
    int
    """
    loops = 0
    inside = False
    for k in range(len(bumps) - count + 1):
        group = bumps[k:k + count]
        xs = [b[1] for b in group]
        ys = [b[2] for b in group]
        mx, my = sum(xs) / count, sum(ys) / count
        tight = group[-1][0] - group[0][0] <= steps and all(
            math.hypot(x - mx, y - my) <= radius for x, y in zip(xs, ys))
        if tight and not inside:
            loops += 1
        inside = tight
    return loops


def min_clearance(poses, edges, params, contacts=None, chunk=2048):
    """Smallest distance between the body outline and the obstacle edges.

    Parameters
    ----------
    poses : numpy.ndarray
        Shape (N, 3): x, y (cm), heading (radians).
    edges : numpy.ndarray
        Shape (S, 2, 2): obstacle edges (cm).
    params : RobotParams
    contacts : numpy.ndarray of bool, optional
        Shape (N,): poses at which pymunk reported contact count as 0.
    chunk : int
        Poses per vectorised batch.

    Returns
    -------
    float
        cm; ``inf`` without poses or edges.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(poses) == 0 or len(edges) == 0:
        return math.inf
    if contacts is not None and np.any(contacts):
        return 0.0
    local = footprint_local(params)
    ea, eb = edges[:, 0, :], edges[:, 1, :]
    ends = edges.reshape(-1, 2)
    best = math.inf
    for k in range(0, len(poses), chunk):
        p = poses[k:k + chunk]
        c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
        # corners (n, 4, 2)
        cx = p[:, 0:1] + c[:, None] * local[None, :, 0] - s[:, None] * local[None, :, 1]
        cy = p[:, 1:2] + s[:, None] * local[None, :, 0] + c[:, None] * local[None, :, 1]
        corners = np.stack([cx, cy], axis=-1)
        d1 = points_segments_distance(corners, ea, eb).min()
        # obstacle end points against the four body edges of each pose
        a = corners
        b = np.roll(corners, -1, axis=1)
        e = b - a  # (n, 4, 2)
        rel = ends[None, None, :, :] - a[:, :, None, :]  # (n, 4, P, 2)
        ee = np.einsum("nkj,nkj->nk", e, e)[:, :, None]
        t = np.clip(np.einsum("nkpj,nkj->nkp", rel, e) / ee, 0.0, 1.0)
        closest = a[:, :, None, :] + t[..., None] * e[:, :, None, :]
        diff = ends[None, None, :, :] - closest
        d2 = np.sqrt(np.einsum("nkpj,nkpj->nkp", diff, diff)).min()
        # an obstacle corner inside the body (deep overlap) means contact
        best = min(best, float(d1), float(d2))
    return max(best, 0.0)


def run_metrics(world):
    """Metrics of a :class:`sim.world.world.World`'s run so far.

    Parameters
    ----------
    world : World

    Returns
    -------
    RunMetrics
    """
    c = world.counters
    info = world.observe()
    clearance = min_clearance(world.trajectory, world.edges, world.params,
                              world.trajectory_contacts)
    return RunMetrics(
        scenario=world.scenario.name,
        reached_goal=bool(world.reached_goal),
        steps=int(world.steps),
        time=world.steps * world.params.period,
        bumps=c["bumps"],
        rewinds=c["rewinds"],
        backward_episodes=c["backward_episodes"],
        backward_steps=c["backward_steps"],
        collisions=c["collisions"],
        path_length=float(c["path_length"]),
        min_clearance=float(clearance),
        final_goal_distance=float(info.goal_distance),
        bump_loops=bump_loops(world.bump_log),
    )
