"""The robot world: a car with eight range finders among walls and boxes.

One :meth:`World.step` is one control period (0.15 s by default): the agent's steering
command ``y in [-1, 1]`` changes the front-wheel angle by eq. (14), the car drives one
period along the bicycle model, pymunk resolves any contact with the static geometry,
the range finders are read, and a bump is detected and handled (backward model,
rewind, or nothing). The returned :class:`StepInfo` tells the caller everything the
firmware needs, including whether learning should pause (backward model active) and
whether the simulator's "go back 100 cycles and restart learning" happened.

Conventions: cm, seconds, degrees at the interface (radians inside). World heading 0 =
+x, counter-clockwise. Front-wheel angle ``phi > 0`` = steer right. Goal angle
``alpha > 0`` = goal on the left. The car's position is the midpoint of its rear axle.

Examples
--------
>>> from sim.world import World
>>> world = World.from_scenario("simple_workspace", seed=1)
>>> info = world.reset()
>>> while not info.done:
...     info = world.step(-1.0 if info.alpha + info.phi > 0 else 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

from .errors import WorldError
from .geometry import (boundary_rectangles, point_in_polygon, polygon_edges,
                       polygons_overlap)
from .robot import RobotParams, footprint_local, footprint_world, steer
from .scenario import BUMP_MODES, Scenario, load_scenario
from .sensors import FRONT_URFS, REAR_URF, URF_NAMES, RayCaster, SensorParams

__all__ = ["World", "StepInfo", "KIND_DRIVE", "KIND_REVERSE", "KIND_BUMP", "KIND_PLACED"]

_ROBOT_TYPE = 1
_OBSTACLE_TYPE = 2

#: Trajectory record kinds (see :attr:`World.trajectory_kinds`).
KIND_PLACED = 0   # put there: the start, or the pose a rewind restored
KIND_DRIVE = 1    # after a forward step
KIND_REVERSE = 2  # after a backward-model step
KIND_BUMP = 3     # after a forward step that bumped (before any rewind)


def _wrap_deg(a):
    """Wrap degrees to (-180, 180]."""
    a = math.fmod(a, 360.0)
    if a > 180.0:
        a -= 360.0
    elif a <= -180.0:
        a += 360.0
    return a


@dataclass(slots=True)
class StepInfo:
    """What the world reports after a reset or a step.

    Attributes
    ----------
    step : int
        Control cycles since the reset (0 after ``reset``).
    readings : numpy.ndarray
        Shape (8,), float64, cm: URF A..H as the sensors report them (noise and
        dropout applied, in ``[0, 660]``; 660 = no echo within range; < 60 = bump zone).
    alpha : float
        Goal angle in the vehicle frame, degrees in (-180, 180]; > 0 = goal on the
        left (docs/paper.md, section 7, eq. 12's alpha).
    goal_distance : float
        Rear-axle midpoint to the goal centre, cm (GD of eq. 20).
    phi : float
        Front-wheel angle, degrees in [-40, 40], > 0 = right.
    x, y : float
        Rear-axle midpoint, cm.
    heading : float
        Heading, degrees in (-180, 180], 0 = +x, counter-clockwise.
    bumped : bool
        A bump was detected at the end of this step: a front URF B..D below 60 cm, or
        a pymunk contact while driving forward.
    collided : bool
        pymunk reported a contact between the body and a wall or box in this step.
    reversing : bool
        This step's motion was the backward model's straight reverse: ``y`` was
        ignored.
    learning_paused : bool
        The backward model is in control after this step: the next ``step``'s ``y``
        will be ignored, and the agent should not learn until this clears.
    rewound : bool
        Rewind mode: the bump put the car back on its path where it was 100 control
        cycles earlier (the observation is from the restored pose); the agent should
        restart learning (new trial: clear traces, no reward for this transition).
    reached_goal : bool
        Within the goal radius; the run is over.
    done : bool
        ``reached_goal`` or the scenario's ``max_steps`` reached.
    """

    step: int
    readings: np.ndarray
    alpha: float
    goal_distance: float
    phi: float
    x: float
    y: float
    heading: float
    bumped: bool = False
    collided: bool = False
    reversing: bool = False
    learning_paused: bool = False
    rewound: bool = False
    reached_goal: bool = False
    done: bool = False

    @property
    def urf(self):
        """Readings by name: ``{"A": cm, ..., "H": cm}``."""
        return dict(zip(URF_NAMES, self.readings.tolist()))

    @property
    def truncated(self):
        """The run was cut off by ``max_steps`` without reaching the goal."""
        return self.done and not self.reached_goal

    def as_dict(self):
        """Plain-Python copy (readings as a dict by URF name), e.g. for JSON."""
        return {
            "step": self.step, "readings": self.urf, "alpha": self.alpha,
            "goal_distance": self.goal_distance, "phi": self.phi, "x": self.x, "y": self.y,
            "heading": self.heading, "bumped": self.bumped, "collided": self.collided,
            "reversing": self.reversing, "learning_paused": self.learning_paused,
            "rewound": self.rewound, "reached_goal": self.reached_goal, "done": self.done,
        }


class World:
    """A scenario's world with one car in it.

    Parameters
    ----------
    scenario : Scenario, str or os.PathLike
        The scenario, a built-in name or a TOML file (see :func:`load_scenario`).
    seed : int, optional
        Seed of the world's ``numpy.random.Generator`` (sensor noise, dropout, start
        jitter). Ignored when ``rng`` is given.
    rng : numpy.random.Generator, optional
        Generator to use instead of a fresh one (the gym environment passes its
        ``np_random``).
    bump_mode : {"backward", "rewind", "none"}, optional
        What a bump does; default: the scenario's ``[run] bump_mode``.
        ``"backward"``: the robot's backward model (learning paused, straight reverse
        until B..D all read > 100 cm or G < 60 cm, at least ``min_backup_steps``).
        ``"rewind"``: the paper's simulator: back to the pose of ``rewind_steps``
        cycles earlier on the path, learning restarts. ``"none"``: counted only.
    robot : RobotParams, optional
        Vehicle and loop constants.
    sensors : SensorParams, optional
        Range-finder model; default: 5 rays over +-15 degrees, 60-660 cm, with the
        scenario's ``[sensors]`` noise and dropout.
    max_steps : int, optional
        Override of the scenario's ``[run] max_steps``.
    start_jitter : (float, float)
        Uniform random offset of the start at each reset: up to this many cm in x and
        in y, and up to this many degrees of heading. Poses that would touch an
        obstacle are redrawn.
    min_backup_steps, max_backup_steps : int
        Least and most control cycles one backward-model episode reverses.
    rewind_steps : int
        How far back a rewind goes (control cycles).
    backup_clear : float
        The backward model ends when every URF of ``backup_urfs`` reads more than
        this (cm).
    backup_steer : float
        Degrees of wheel angle while the backward model reverses (0: straight, the
        paper's). Above 0 the wheel turns towards the nearer side (A, B against D, E)
        so that the car's front swings away from it: a three-point turn, not the
        paper's backward model (an option measured in docs/world.md).
    backup_urfs : str
        The URFs of that exit test: the paper's "all front URFs" (Sec. VI), read as
        the three that detect a bump, B..D (A..E: the five front ones of Sec. IV-B;
        docs/world.md measures both).
    contact_bumps : bool
        Whether a pymunk contact while driving forward counts as a bump.

    Attributes
    ----------
    scenario : Scenario
    params : RobotParams
    sensor_params : SensorParams
    bump_mode : str
    max_steps : int
    rng : numpy.random.Generator
        Source of all randomness (start jitter, noise, dropout).
    obstacles : list of numpy.ndarray
        Convex outlines (4, 2) of walls and boxes, cm.
    edges : numpy.ndarray
        (S, 2, 2) obstacle edges the range finders are cast against, cm.
    caster : RayCaster

    Notes
    -----
    The world is reset on construction, so :meth:`observe` is valid at once; each
    :meth:`reset` starts a new run (drawing a new start jitter from ``rng``).
    """

    def __init__(self, scenario, *, seed=None, rng=None, bump_mode=None,
                 robot: RobotParams | None = None, sensors: SensorParams | None = None,
                 max_steps=None, start_jitter=(0.0, 0.0), min_backup_steps=10,
                 max_backup_steps=60, rewind_steps=100, backup_clear=100.0,
                 backup_urfs="BCD", backup_steer=0.0, contact_bumps=True):
        sc = load_scenario(scenario)
        self.scenario: Scenario = sc
        self.params = robot if robot is not None else RobotParams()
        self.sensor_params = sensors if sensors is not None else SensorParams(
            noise_sigma=sc.noise_sigma, dropout=sc.dropout)
        mode = sc.bump_mode if bump_mode is None else bump_mode
        if mode not in BUMP_MODES:
            raise WorldError(f"bump_mode '{mode}' is not allowed; allowed: {', '.join(BUMP_MODES)}")
        self.bump_mode = mode
        self.max_steps = int(sc.max_steps if max_steps is None else max_steps)
        if self.max_steps < 1:
            raise WorldError(f"max_steps = {self.max_steps} is out of range; allowed: >= 1")
        self.start_jitter = (float(start_jitter[0]), float(start_jitter[1]))
        self.min_backup_steps = int(min_backup_steps)
        self.max_backup_steps = int(max_backup_steps)
        self.rewind_steps = int(rewind_steps)
        self.backup_clear = float(backup_clear)
        if not backup_urfs or any(u not in URF_NAMES for u in backup_urfs):
            raise WorldError(f"backup_urfs {backup_urfs!r} is not allowed; allowed: letters of "
                             f"{''.join(URF_NAMES)}")
        self._backup_idx = [URF_NAMES.index(u) for u in backup_urfs]
        self.backup_steer = float(backup_steer)
        if not 0.0 <= self.backup_steer <= self.params.phi_max:
            raise WorldError(f"backup_steer {backup_steer!r} is out of range; allowed: 0 to "
                             f"{self.params.phi_max:g} degrees")
        self._backup_phi = 0.0
        self.contact_bumps = bool(contact_bumps)
        self.rng = rng if rng is not None else np.random.default_rng(seed)

        # Static geometry: obstacles (walls, boxes) and the boundary slabs.
        self.obstacles = [poly for _, poly in sc.obstacle_polygons()]
        self.boundary = boundary_rectangles(sc.size)
        self.edges = self._visible_edges()
        self.caster = RayCaster(self.edges, self.sensor_params)
        self._build_space()
        self._last = None
        self.reset()

    @classmethod
    def from_scenario(cls, scenario, **kwargs):
        """Build a world from a :class:`Scenario`, a built-in name or a file path.

        Parameters
        ----------
        scenario : Scenario, str or os.PathLike
        **kwargs
            As for :class:`World` (``seed``, ``bump_mode``, ``robot``, ...).

        Returns
        -------
        World
        """
        return cls(scenario, **kwargs)

    # ------------------------------------------------------------------ construction

    def _visible_edges(self):
        """Obstacle edges a ray from inside the world can reach, (S, 2, 2) cm.

        Edges on or beyond the world boundary are dropped, and so are edges that lie
        inside another obstacle (caps at joints and T-junctions). The boundary adds its
        four inner faces.
        """
        w, h = self.scenario.size
        eps = 1e-6
        edges = []
        for i, poly in enumerate(self.obstacles):
            for a, b in polygon_edges(poly):
                if (a[0] <= eps and b[0] <= eps) or (a[1] <= eps and b[1] <= eps) or \
                        (a[0] >= w - eps and b[0] >= w - eps) or \
                        (a[1] >= h - eps and b[1] >= h - eps):
                    continue
                hidden = False
                for j, other in enumerate(self.obstacles):
                    if j != i and _strictly_inside(a, other) and _strictly_inside(b, other):
                        hidden = True
                        break
                if not hidden:
                    edges.append((a, b))
        corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
        for k in range(4):
            edges.append((corners[k], corners[(k + 1) % 4]))
        return np.array(edges, dtype=float)

    def _build_space(self):
        p = self.params
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.collision_slop = 0.05  # cm of allowed overlap
        static = space.static_body
        for poly in self.obstacles + self.boundary:
            shape = pymunk.Poly(static, [tuple(v) for v in poly])
            shape.friction = 0.3
            shape.elasticity = 0.0
            shape.collision_type = _OBSTACLE_TYPE
            space.add(shape)
        mass = 100.0
        # Moment about the rear axle (the body's origin and centre of gravity).
        d = p.length / 2.0 - p.rear_overhang
        moment = mass * (p.length ** 2 + p.width ** 2) / 12.0 + mass * d * d
        body = pymunk.Body(mass, moment)
        shape = pymunk.Poly(body, [tuple(v) for v in footprint_local(p)])
        shape.friction = 0.3
        shape.elasticity = 0.0
        shape.collision_type = _ROBOT_TYPE
        space.add(body, shape)
        # The drive: a kinematic control body moving as the bicycle model says, tied
        # to the car by velocity-only joints of bounded force (pymunk's top-down
        # vehicle pattern). In free space the car's velocity is also set directly, so
        # it follows the kinematics exactly; in contact only the joints drive it and
        # pymunk's contact solver stops it at the obstacle (setting the velocity of a
        # body pressed against a wall would push it in by v * dt every substep).
        dt = p.period / p.substeps
        v_max = max(p.speed, p.reverse_speed)
        w_max = v_max * math.tan(math.radians(p.phi_max)) / p.wheelbase
        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        pivot = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = 2.0 * mass * v_max / dt
        gear = pymunk.GearJoint(control, body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = 2.0 * moment * w_max / dt
        space.add(control, pivot, gear)
        space.on_collision(_ROBOT_TYPE, _OBSTACLE_TYPE, begin=self._on_begin,
                           pre_solve=self._on_touch)
        self._space = space
        self._body = body
        self._control = control
        self._dt_sub = dt
        self._mid_x = p.length / 2.0 - p.rear_overhang  # body midpoint, vehicle frame
        self._touch = False
        self._touch_rear = False

    def _on_begin(self, arbiter, space, data):
        self._contacts += 1
        self._on_touch(arbiter, space, data)

    def _on_touch(self, arbiter, space, data):
        self._touch = True
        # Where on the body? The backward model stops on a contact behind the car.
        body = self._body
        for cp in arbiter.contact_point_set.points:
            if body.world_to_local(cp.point_a).x < self._mid_x:
                self._touch_rear = True

    # ------------------------------------------------------------------ running

    def reset(self, seed=None, rng=None):
        """Put the car at the start and clear all counters.

        Parameters
        ----------
        seed : int, optional
            Re-seed the world's generator first.
        rng : numpy.random.Generator, optional
            Use this generator from now on (takes precedence over ``seed``).

        Returns
        -------
        StepInfo
            The observation at the start (``step`` 0, no events).
        """
        if rng is not None:
            self.rng = rng
        elif seed is not None:
            self.rng = np.random.default_rng(seed)
        sc = self.scenario
        x, y, heading = sc.start[0], sc.start[1], sc.heading
        jx, jh = self.start_jitter
        if jx > 0 or jh > 0:
            for _ in range(20):
                cx = x + self.rng.uniform(-jx, jx)
                cy = y + self.rng.uniform(-jx, jx)
                ch = heading + self.rng.uniform(-jh, jh)
                if self._pose_is_free(cx, cy, math.radians(ch)):
                    x, y, heading = cx, cy, ch
                    break
        psi = math.radians(heading)
        self._place(x, y, psi)
        self._phi = float(sc.phi)
        self._steps = 0
        self._backing = False
        self._backup_count = 0
        self._bump_log = []
        self._rewinds = 0
        self._backward_steps = 0
        self._backward_episodes = 0
        self._contacts = 0
        self._prev_bump = False
        self._path_length = 0.0
        self._done = False
        self._reached = False
        self._path = [(x, y, psi, self._phi)]
        self._rec = [(x, y, psi)]
        self._rec_kind = [KIND_PLACED]
        self._rec_touch = [False]
        self._last = self._info(self._read(x, y, psi), x, y, psi)
        return self._last

    def _pose_is_free(self, x, y, psi):
        body = footprint_world(x, y, psi, self.params)
        w, h = self.scenario.size
        if body[:, 0].min() < 0 or body[:, 1].min() < 0 or body[:, 0].max() > w or \
                body[:, 1].max() > h:
            return False
        return not any(polygons_overlap(body, poly) for poly in self.obstacles)

    def _place(self, x, y, psi):
        for body in (self._body, self._control):
            body.position = (x, y)
            body.angle = psi
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
        self._space.reindex_shapes_for_body(self._body)
        self._touch = False

    def _read(self, x, y, psi):
        """Sensor readings at a pose, as reported (noise, dropout, clipping), cm."""
        sp = self.sensor_params
        r = self.caster.cast(x, y, psi)
        np.minimum(r, sp.r_max, out=r)
        if sp.noise_sigma > 0.0:
            noisy = r + self.rng.normal(0.0, sp.noise_sigma, r.shape[0])
            np.clip(noisy, 0.0, sp.r_max, out=noisy)
            r = np.where(r < sp.r_max, noisy, r)
        if sp.dropout > 0.0:
            r[self.rng.random(r.shape[0]) < sp.dropout] = sp.r_max
        return r

    def _info(self, readings, x, y, psi, bumped=False, collided=False, reversing=False,
              rewound=False):
        gx, gy = self.scenario.goal
        dx, dy = gx - x, gy - y
        gd = math.hypot(dx, dy)
        alpha = _wrap_deg(math.degrees(math.atan2(dy, dx) - psi))
        return StepInfo(self._steps, readings, alpha, gd, self._phi, x, y,
                        _wrap_deg(math.degrees(psi)), bumped, collided, reversing,
                        self._backing, rewound, self._reached, self._done)

    def step(self, y):
        """Advance one control period.

        The period's phases, in order: :meth:`_drive` (wheel angle by eq. (14), the
        bicycle model through pymunk's substeps), :meth:`_read` (the eight URFs),
        :meth:`_back_up` while the backward model reverses, else :meth:`_detect_bump`,
        :meth:`_record` (the track), :meth:`_rewind` after a bump in ``"rewind"``
        mode, and :meth:`_check_goal`.

        Parameters
        ----------
        y : float
            Steering command in [-1, 1] (clipped): eq. (14) changes the wheel angle by
            ``5 y`` degrees. Ignored while the backward model reverses.

        Returns
        -------
        StepInfo

        Raises
        ------
        RuntimeError
            If the run is already over (``done``); call :meth:`reset`.
        ValueError
            If ``y`` is NaN.
        """
        if self._done:
            raise RuntimeError("the run is over (done); call reset() first")
        y = float(y)
        if y != y:
            raise ValueError("steering command y is NaN")
        reversing = self._backing
        touched = self._drive(y, reversing)
        x, yy = self._body.position
        psi = self._body.angle
        self._steps += 1
        readings = self._read(x, yy, psi)
        if reversing:
            bumped, kind = self._back_up(readings)
        else:
            bumped, kind = self._detect_bump(readings, touched, x, yy)
        self._record(x, yy, psi, kind, touched)
        rewound = bumped and self.bump_mode == "rewind"
        if rewound:
            x, yy, psi, readings = self._rewind()
        else:
            self._path.append((x, yy, psi, self._phi))
        self._check_goal(x, yy)
        self._last = self._info(readings, x, yy, psi, bumped, touched, reversing, rewound)
        return self._last

    def _drive(self, y, reversing):
        """One period of driving: the wheel angle (eq. 14; straight back while
        reversing), then the bicycle model through pymunk's substeps. Returns whether
        the car touched the geometry."""
        p = self.params
        if reversing:
            phi = self._backup_phi
            v = -p.reverse_speed
        else:
            phi = steer(self._phi, y, p)
            v = p.speed
        self._phi = phi
        omega = -v * math.tan(math.radians(phi)) / p.wheelbase  # rad/s, > 0 = left
        body = self._body
        control = self._control
        space = self._space
        dt = self._dt_sub
        half = 0.5 * omega * dt
        x0, y0 = body.position
        touched = False
        self._touch_rear = False
        control.angular_velocity = omega
        for _ in range(p.substeps):
            a = body.angle + half  # midpoint heading over the substep
            vel = (v * math.cos(a), v * math.sin(a))
            control.velocity = vel
            if not self._touch:  # free: follow the kinematics exactly
                body.velocity = vel
                body.angular_velocity = omega
            self._touch = False  # set again by pre_solve while in contact
            space.step(dt)
            touched = touched or self._touch
        x, yy = body.position
        self._path_length += math.hypot(x - x0, yy - y0)
        return touched

    def _front(self, readings):
        """The shortest of the front URFs that detect a bump (cm)."""
        return min(readings[FRONT_URFS[0]], readings[FRONT_URFS[1]], readings[FRONT_URFS[2]])

    def _back_up(self, readings):
        """One step of the backward model: it ends at an obstacle behind, after
        ``max_backup_steps``, or once the front is clear after ``min_backup_steps``.
        Returns ``(bumped, kind)``: reversing never bumps."""
        self._backward_steps += 1
        self._backup_count += 1
        n = self._backup_count
        if (readings[REAR_URF] < self.sensor_params.r_min or self._touch_rear
                or n >= self.max_backup_steps
                or (n >= self.min_backup_steps
                    and min(readings[k] for k in self._backup_idx) > self.backup_clear)):
            self._backing = False
        return False, KIND_REVERSE

    def _detect_bump(self, readings, touched, x, y):
        """A bump: a front URF below r_min, or (``contact_bumps``) a touch. It is
        counted (logged with the step and the pose ``x, y``: :attr:`bump_log`), and in
        ``"backward"`` mode starts the backward model. Returns ``(bumped, kind)``."""
        cond = self._front(readings) < self.sensor_params.r_min or \
            (touched and self.contact_bumps)
        bumped = False
        kind = KIND_DRIVE
        if cond:
            bumped = True
            kind = KIND_BUMP
            # "none" counts rising edges only; the other modes every bump
            if self.bump_mode != "none" or not self._prev_bump:
                self._bump_log.append((self._steps, float(x), float(y)))
            if self.bump_mode == "backward":
                self._backing = True
                if self.backup_steer:
                    # reversing with the wheel towards the near side turns the front away
                    left = min(readings[0], readings[1])
                    right = min(readings[3], readings[4])
                    self._backup_phi = -self.backup_steer if left < right else self.backup_steer
                self._backup_count = 0
                self._backward_episodes += 1
        self._prev_bump = cond
        return bumped, kind

    def _record(self, x, y, psi, kind, touched):
        """Append a pose to the recorded track (what plots and metrics read)."""
        self._rec.append((x, y, psi))
        self._rec_kind.append(kind)
        self._rec_touch.append(touched)

    def _rewind(self):
        """The paper's simulator after a bump: back ``rewind_steps`` poses along the
        path, and read the sensors there. Returns ``(x, y, psi, readings)``."""
        self._rewinds += 1
        idx = max(0, len(self._path) - self.rewind_steps)
        x, y, psi, self._phi = self._path[idx]
        del self._path[idx + 1:]
        self._place(x, y, psi)
        readings = self._read(x, y, psi)
        self._record(x, y, psi, KIND_PLACED, False)
        return x, y, psi, readings

    def _check_goal(self, x, y):
        """The run is over at the goal or after ``max_steps``."""
        gx, gy = self.scenario.goal
        if math.hypot(gx - x, gy - y) <= self.scenario.goal_radius:
            self._reached = True
        if self._reached or self._steps >= self.max_steps:
            self._done = True

    def observe(self):
        """The current observation: the :class:`StepInfo` of the last reset or step."""
        return self._last

    def true_readings(self):
        """Noise-free readings at the current pose, clipped to 660, cm, shape (8,)."""
        x, y = self._body.position
        r = self.caster.cast(x, y, self._body.angle)
        return np.minimum(r, self.sensor_params.r_max, out=r)

    # ------------------------------------------------------------------ state

    @property
    def pose(self):
        """``(x, y, heading)``: rear-axle midpoint (cm) and heading (degrees)."""
        x, y = self._body.position
        return (x, y, _wrap_deg(math.degrees(self._body.angle)))

    @property
    def phi(self):
        """Front-wheel angle (degrees, > 0 = right)."""
        return self._phi

    @property
    def steps(self):
        """Control cycles since the reset."""
        return self._steps

    @property
    def done(self):
        """Whether the run is over."""
        return self._done

    @property
    def reached_goal(self):
        """Whether the goal has been reached."""
        return self._reached

    @property
    def backing(self):
        """Whether the backward model is in control."""
        return self._backing

    @property
    def counters(self):
        """Event counts since the reset.

        Returns
        -------
        dict
            ``bumps`` (bump events), ``rewinds``, ``backward_episodes``,
            ``backward_steps`` (cycles spent reversing), ``collisions`` (pymunk
            contact begins), ``path_length`` (cm driven, forward and back).
        """
        return {"bumps": len(self._bump_log), "rewinds": self._rewinds,
                "backward_episodes": self._backward_episodes,
                "backward_steps": self._backward_steps, "collisions": self._contacts,
                "path_length": self._path_length}

    @property
    def bump_log(self):
        """Every counted bump as ``(step, x, y)``: control cycle and rear-axle
        midpoint (cm), in order."""
        return list(self._bump_log)

    @property
    def trajectory(self):
        """Recorded poses, shape (N, 3): x, y (cm), heading (radians); start first.

        A rewind records the pose it jumped from (a bump) and the restored pose.
        """
        return np.array(self._rec, dtype=float)

    @property
    def trajectory_kinds(self):
        """Kind of each recorded pose (``KIND_*`` constants), shape (N,)."""
        return np.array(self._rec_kind, dtype=np.int8)

    @property
    def trajectory_contacts(self):
        """Whether pymunk reported a contact in the step that ended at each pose, (N,)."""
        return np.array(self._rec_touch, dtype=bool)

    def footprint(self):
        """The body outline at the current pose, (4, 2) cm."""
        x, y = self._body.position
        return footprint_world(x, y, self._body.angle, self.params)

    def metrics(self):
        """Run metrics so far, see :class:`sim.world.metrics.RunMetrics`."""
        from .metrics import run_metrics

        return run_metrics(self)


def _strictly_inside(point, poly, eps=1e-6):
    """Whether a point is inside a convex polygon or on its boundary (within eps)."""
    if point_in_polygon(point, poly):
        return True
    # On an edge within eps counts too.
    for a, b in polygon_edges(poly):
        e = b - a
        ll = float(e @ e)
        t = min(1.0, max(0.0, float((np.asarray(point) - a) @ e) / ll))
        if np.hypot(*(np.asarray(point) - (a + t * e))) <= eps:
            return True
    return False
