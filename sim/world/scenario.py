"""Scenario files: a world, a start pose, a goal and a task, in TOML.

Format (cm and degrees; ``#`` marks optional keys with their defaults)::

    name = "two_rooms"
    description = "one line"
    [world]
    size = [1200, 1200]               # width, height; the outer boundary is a wall
    walls = [[[0, 600], [500, 600]]]  # polylines of [x, y] points, or
                                      # { points = [[x, y], ...], thickness = 20 }
    # wall_thickness = 10             # default thickness of the walls above
    boxes = [{ center = [300, 350], size = [120, 80], angle = 0 }]  # angle: degrees
    [robot]
    start = [400, 50]                 # midpoint of the rear axle
    heading = 90                      # 0 = +x, counter-clockwise
    # phi = 0                         # initial front-wheel angle, > 0 = right
    [goal]
    position = [500, 800]
    radius = 40                       # reaching it ends the run
    [run]
    task = "safety_ensurance"         # goal_seeking | cruise | safety_ensurance
    max_steps = 3000
    # bump_mode = "backward"          # backward | rewind | none
    [sensors]                         # optional table
    # noise_sigma = 0                 # cm, Gaussian noise on every reading
    # dropout = 0                     # probability that a reading is lost (reads 660)

``walls`` and ``boxes`` may be left out (an empty room). Every coordinate and length
lies within +-1e6 cm (:data:`MAX_CM`); a UTF-8 byte order mark is allowed. A bad file raises
:class:`~sim.world.errors.WorldError` with one line naming the file, the key and what is
allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

from pydantic import AfterValidator, BeforeValidator, Field

from hdl.contract.validation import (Allowed, Table, Unit, fail, mistake, number_text,
                                     parse_toml, read_text, show, validate)
from .errors import WorldError
from .geometry import (box_corners, point_in_polygon, polygons_overlap,
                       wall_rectangles)
from .robot import RobotParams, footprint_world

__all__ = [
    "TASKS", "BUMP_MODES", "BUILTIN_SCENARIOS", "Wall", "Box", "Scenario",
    "load_scenario", "parse_scenario", "scenario_from_dict", "builtin_names", "make_scenario",
    "ScenarioFile",
]

#: The tasks a run can have (the paper's experiments, Sec. VI).
TASKS = ("goal_seeking", "cruise", "safety_ensurance")
#: What a bump does: the robot's backward model, the paper's simulator's rewind of
#: 100 control cycles, or nothing (counted only).
BUMP_MODES = ("backward", "rewind", "none")
#: Built-in scenarios, in the order of the paper's Fig. 8 (a)-(d).
BUILTIN_SCENARIOS = ("open_place", "corridor", "simple_workspace", "two_rooms")

DEFAULT_WALL_THICKNESS = 10.0

@dataclass(frozen=True)
class Wall:
    """A thick wall along a polyline.

    Attributes
    ----------
    points : tuple of (float, float)
        Vertices (cm).
    thickness : float
        Thickness (cm), centred on the polyline.
    """

    points: tuple
    thickness: float = DEFAULT_WALL_THICKNESS

    def rectangles(self):
        """The wall as convex pieces, see :func:`sim.world.geometry.wall_rectangles`."""
        return wall_rectangles(self.points, self.thickness)


@dataclass(frozen=True)
class Box:
    """A rectangular obstacle.

    Attributes
    ----------
    center : (float, float)
        Centre (cm).
    size : (float, float)
        Width and height before rotation (cm).
    angle : float
        Rotation, degrees counter-clockwise.
    """

    center: tuple
    size: tuple
    angle: float = 0.0

    def corners(self):
        """Corners (4, 2), cm, counter-clockwise."""
        return box_corners(self.center, self.size, self.angle)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build one with :func:`load_scenario`.

    Attributes
    ----------
    name, description : str
    size : (float, float)
        World width and height (cm); the world is ``[0, W] x [0, H]``, walled.
    walls : tuple of Wall
    boxes : tuple of Box
    start : (float, float)
        Start of the rear-axle midpoint (cm).
    heading : float
        Start heading (degrees, 0 = +x, counter-clockwise).
    phi : float
        Start front-wheel angle (degrees, > 0 = right).
    goal : (float, float)
        Goal centre (cm).
    goal_radius : float
        Reaching within this distance of the goal ends the run (cm).
    task : str
        One of :data:`TASKS`.
    max_steps : int
        Control cycles before the run is cut off.
    bump_mode : str
        One of :data:`BUMP_MODES`.
    noise_sigma : float
        Range-finder noise (cm).
    dropout : float
        Range-finder dropout probability.
    sensors_given : bool
        Whether the scenario has a ``[sensors]`` table: then the evaluation protocol
        (:mod:`sim.evaluate`) keeps its noise and dropout, else it applies its own.
    source : str
        Where it came from (file path or ``builtin:NAME``), for messages.
    """

    name: str
    description: str
    size: tuple
    walls: tuple = ()
    boxes: tuple = ()
    start: tuple = (0.0, 0.0)
    heading: float = 0.0
    phi: float = 0.0
    goal: tuple = (0.0, 0.0)
    goal_radius: float = 40.0
    task: str = "safety_ensurance"
    max_steps: int = 3000
    bump_mode: str = "backward"
    noise_sigma: float = 0.0
    dropout: float = 0.0
    sensors_given: bool = False
    source: str = field(default="<dict>", compare=False)

    def obstacle_polygons(self):
        """Convex outlines of every wall piece and box (not the boundary).

        Returns
        -------
        list of (str, numpy.ndarray)
            ``(label, corners)`` with labels like ``"walls[0]"`` and ``"boxes[1]"``.
        """
        out = []
        for i, wall in enumerate(self.walls):
            for rect in wall.rectangles():
                out.append((f"walls[{i}]", rect))
        for i, box in enumerate(self.boxes):
            out.append((f"boxes[{i}]", box.corners()))
        return out

    def with_changes(self, **changes):
        """A copy with some fields replaced, validated again."""
        if "noise_sigma" in changes or "dropout" in changes:
            changes.setdefault("sensors_given", True)
        new = replace(self, **changes)
        return scenario_from_dict(new.to_dict(), source=self.source)

    def to_dict(self):
        """The scenario as the nested dict a TOML file would hold."""
        d = {
            "name": self.name,
            "description": self.description,
            "world": {
                "size": list(self.size),
                "walls": [_wall_to_toml(w) for w in self.walls],
                "boxes": [{"center": list(b.center), "size": list(b.size), "angle": b.angle}
                          for b in self.boxes],
            },
            "robot": {"start": list(self.start), "heading": self.heading, "phi": self.phi},
            "goal": {"position": list(self.goal), "radius": self.goal_radius},
            "run": {"task": self.task, "max_steps": self.max_steps, "bump_mode": self.bump_mode},
        }
        if self.sensors_given:
            d["sensors"] = {"noise_sigma": self.noise_sigma, "dropout": self.dropout}
        return d

    def to_toml(self):
        """The scenario as TOML text that :func:`parse_scenario` reads back."""
        import tomli_w

        return tomli_w.dumps(self.to_dict())


def _wall_to_toml(wall):
    pts = [list(p) for p in wall.points]
    if wall.thickness == DEFAULT_WALL_THICKNESS:
        return pts
    return {"points": pts, "thickness": wall.thickness}


# --------------------------------------------------------------------------- loading


def builtin_names():
    """Names of the built-in scenarios, in the order of the paper's Fig. 8 then others.

    Returns
    -------
    list of str
    """
    folder = resources.files("sim.world") / "scenarios"
    found = sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))
    ordered = [n for n in BUILTIN_SCENARIOS if n in found]
    return ordered + [n for n in found if n not in ordered]


def load_scenario(spec):
    """Load a scenario from a built-in name, a file path, or pass one through.

    Parameters
    ----------
    spec : str, os.PathLike or Scenario
        A built-in name (see :func:`builtin_names`), a path to a ``.toml`` file, or
        a :class:`Scenario` (returned as is).

    Returns
    -------
    Scenario

    Raises
    ------
    WorldError
        Missing file, unknown name, TOML syntax error or an invalid scenario.
    """
    if isinstance(spec, Scenario):
        return spec
    text = str(spec)
    path = Path(text)
    names = builtin_names()
    try:
        exists, is_dir = path.exists(), path.is_dir()
    except (OSError, ValueError) as exc:   # a name too long, a NUL byte
        raise WorldError(f"scenario {show(text)}: not a usable file name "
                         f"({getattr(exc, 'strerror', None) or exc}); allowed: a path to a "
                         f".toml file or one of {', '.join(names)}") from None
    if text in names and not exists:
        res = resources.files("sim.world") / "scenarios" / f"{text}.toml"
        return parse_scenario(res.read_text(encoding="utf-8"), source=f"builtin:{text}")
    if not exists:
        raise WorldError(
            f"scenario '{text}' not found: no such file and no built-in of that name; "
            f"allowed: a path to a .toml file or one of {', '.join(names)}")
    if is_dir:
        raise WorldError(f"scenario '{text}' is a directory; allowed: a .toml file or a "
                         f"built-in name")
    return parse_scenario(read_text(path, "scenario", WorldError), source=text)


def parse_scenario(text, source="<string>"):
    """Parse and validate scenario TOML text.

    Parameters
    ----------
    text : str
        TOML.
    source : str
        Name used in error messages.

    Returns
    -------
    Scenario
    """
    return scenario_from_dict(parse_toml(text, source, "scenario", WorldError), source=source)


def scenario_from_dict(data, source="<dict>"):
    """Validate a nested dict (as TOML gives) and build the :class:`Scenario`.

    Parameters
    ----------
    data : dict
    source : str
        Name used in error messages.

    Returns
    -------
    Scenario
    """
    sc = _scenario(validate(ScenarioFile, data, source, WorldError), source)
    _geometry(sc, data, RobotParams())
    return sc


def make_scenario(*, name="custom", description="", size=(1200.0, 1200.0), walls=(),
                  boxes=(), start=(100.0, 100.0), heading=0.0, phi=0.0, goal=None,
                  goal_radius=40.0, task="safety_ensurance", max_steps=3000,
                  bump_mode="backward", noise_sigma=None, dropout=None, source="<code>"):
    """Build and validate a scenario in code (same rules as a file).

    Parameters
    ----------
    walls : sequence
        Polylines ``[(x, y), ...]`` (10 cm thick) or :class:`Wall` objects.
    boxes : sequence
        ``{"center": (x, y), "size": (w, h), "angle": deg}`` dicts or :class:`Box`.
    goal : (float, float), optional
        Default: 50 cm inside the top-right corner.
    noise_sigma, dropout : float, optional
        Given (either): the scenario has a ``[sensors]`` table (the other 0).
    Other parameters
        As the attributes of :class:`Scenario` (cm, degrees).

    Returns
    -------
    Scenario
    """
    if goal is None:
        goal = (size[0] - 50.0, size[1] - 50.0)
    wall_items = []
    for w in walls:
        if isinstance(w, Wall):
            wall_items.append({"points": [list(p) for p in w.points], "thickness": w.thickness})
        else:
            wall_items.append([list(p) for p in w])
    box_items = []
    for b in boxes:
        if isinstance(b, Box):
            box_items.append({"center": list(b.center), "size": list(b.size), "angle": b.angle})
        else:
            box_items.append({k: (list(v) if isinstance(v, (tuple, list)) else v)
                              for k, v in dict(b).items()})
    data = {
        "name": name, "description": description,
        "world": {"size": list(size), "walls": wall_items, "boxes": box_items},
        "robot": {"start": list(start), "heading": heading, "phi": phi},
        "goal": {"position": list(goal), "radius": goal_radius},
        "run": {"task": task, "max_steps": max_steps, "bump_mode": bump_mode},
    }
    if noise_sigma is not None or dropout is not None:
        data["sensors"] = {"noise_sigma": noise_sigma or 0.0, "dropout": dropout or 0.0}
    return scenario_from_dict(data, source=source)


# --------------------------------------------------------------------------- validation


#: The largest coordinate or length a scenario may give, in cm (10 km; the robot is
#: 120 cm long, its range finders reach 660 cm).
MAX_CM = 1e6
_CM = number_text(MAX_CM)

Point = Annotated[list[Annotated[float, Field(ge=-MAX_CM, le=MAX_CM)]],
                  Field(min_length=2, max_length=2),
                  Allowed(f"[x, y], two numbers in cm from -{_CM} to {_CM}")]
Extent = Annotated[list[Annotated[float, Field(gt=0, le=MAX_CM)]],
                   Field(min_length=2, max_length=2),
                   Allowed(f"[width, height], two numbers in cm: width > 0 and height > 0, "
                           f"at most {_CM}")]
Length = Annotated[float, Field(gt=0, le=MAX_CM), Unit("cm")]
Polyline = Annotated[list[Point], Field(min_length=2)]
Degrees = Annotated[float, Unit("degrees")]


def _no_repeats(points):
    for j in range(1, len(points)):
        if points[j] == points[j - 1]:
            raise mistake("repeats the point before it", "consecutive points that differ",
                          key=(j,), value=points[j])
    return points


def _nonblank(text):
    if not text.strip():
        raise ValueError("empty")
    return text


class WallTable(Table):
    """A thick wall along a polyline; written as its points alone, it has the world's
    wall_thickness."""

    shorthand = "points"
    points: Annotated[Polyline, AfterValidator(_no_repeats),
                      Allowed("a polyline of at least two [x, y] points (cm)")]
    """The polyline's vertices [x, y], cm."""
    thickness: Length = Field(None, json_schema_extra=lambda s: s.pop("default"))
    """Thickness, cm, centred on the polyline (default: [world] wall_thickness)."""


def _wall_table(value):
    return {"points": value} if isinstance(value, list) else value


class BoxTable(Table):
    """A rectangular obstacle."""

    center: Point
    """Centre [x, y], cm."""
    size: Extent
    """[width, height] before rotation, cm."""
    angle: Degrees = 0.0
    """Rotation, degrees counter-clockwise."""


class WorldTable(Table):
    """[world]: the room, its walls and its boxes."""

    size: Extent
    """[width, height] of the world, cm; the outer boundary is a wall."""
    walls: Annotated[list[Annotated[WallTable, BeforeValidator(
        _wall_table, json_schema_input_type=Polyline | WallTable)]],
        Allowed("a list of polylines [[x, y], ...] (cm) or tables { points = [[x, y], ...], "
                "thickness = T }")] = []
    """Polylines of [x, y] points, or { points = [[x, y], ...], thickness = 20 }."""
    boxes: Annotated[list[BoxTable], Allowed("a list of tables { center = [x, y], size = "
                                             "[w, h], angle = 0 }")] = []
    """Boxes { center = [x, y], size = [w, h], angle = 0 }."""
    wall_thickness: Length = DEFAULT_WALL_THICKNESS
    """Default thickness of the walls, cm."""


class RobotTable(Table):
    """[robot]: the start pose."""

    start: Point
    """Start of the rear-axle midpoint [x, y], cm."""
    heading: Degrees
    """Start heading, degrees: 0 = +x, counter-clockwise."""
    phi: Annotated[float, Field(ge=-RobotParams().phi_max, le=RobotParams().phi_max),
                   Unit("degrees")] = 0.0
    """Initial front-wheel angle, degrees, > 0 = right."""


class GoalTable(Table):
    """[goal]: where the run ends."""

    position: Point
    """The goal's centre [x, y], cm, in free space inside the world."""
    radius: Length
    """Reaching within this distance of the goal ends the run, cm."""


class RunTable(Table):
    """[run]: the task and its length."""

    task: Literal[TASKS]
    """The paper's experiment: goal_seeking, cruise or safety_ensurance."""
    max_steps: Annotated[int, Field(ge=1)]
    """Control cycles before the run is cut off."""
    bump_mode: Literal[BUMP_MODES] = "backward"
    """What a bump does: backward (the robot's model), rewind (100 cycles), none."""


class SensorsTable(Table):
    """[sensors]: the range finders' noise (given: the evaluation protocol keeps it)."""

    noise_sigma: Annotated[float, Field(ge=0, le=MAX_CM), Unit("cm")] = 0.0
    """Gaussian noise on every reading, cm."""
    dropout: Annotated[float, Field(ge=0, lt=1)] = 0.0
    """The probability that a reading is lost (it reads 660)."""


class ScenarioFile(Table):
    """A scenario file: a world, a start pose, a goal and a task (docs/world.md)."""

    name: Annotated[str, AfterValidator(_nonblank), Allowed("a non-empty string")]
    """The scenario's name."""
    description: str
    """One line about it."""
    world: WorldTable
    """The room."""
    robot: RobotTable
    """The start pose."""
    goal: GoalTable
    """The goal."""
    run: RunTable
    """The task."""
    sensors: SensorsTable = Field(None, json_schema_extra=lambda s: s.pop("default"))
    """Optional: the range finders' noise and dropout."""


def _scenario(f, source):
    """The :class:`Scenario` of a validated file."""
    w = f.world
    walls = tuple(Wall(points=tuple((x, y) for x, y in wl.points),
                       thickness=w.wall_thickness if wl.thickness is None else wl.thickness)
                  for wl in w.walls)
    boxes = tuple(Box(center=tuple(b.center), size=tuple(b.size), angle=b.angle)
                  for b in w.boxes)
    sensors = f.sensors or SensorsTable()
    return Scenario(name=f.name, description=f.description, size=tuple(w.size), walls=walls,
                    boxes=boxes, start=tuple(f.robot.start), heading=f.robot.heading,
                    phi=f.robot.phi, goal=tuple(f.goal.position), goal_radius=f.goal.radius,
                    task=f.run.task, max_steps=f.run.max_steps, bump_mode=f.run.bump_mode,
                    noise_sigma=sensors.noise_sigma, dropout=sensors.dropout,
                    sensors_given=f.sensors is not None, source=source)


def _geometry(sc, data, params):
    """The checks that need the whole scenario: the goal in free space inside the world,
    the car's body clear of the boundary and the obstacles."""
    def bad(loc, value, problem, allowed):
        fail(sc.source, ScenarioFile, data, loc, value, allowed, problem, error=WorldError)

    w, h = sc.size
    gx, gy = sc.goal
    if not (0 < gx < w and 0 < gy < h):
        bad(("goal", "position"), list(sc.goal), "is outside the world",
            f"0 < x < {number_text(w)} and 0 < y < {number_text(h)} ([world] size)")
    polys = sc.obstacle_polygons()
    for label, poly in polys:
        if point_in_polygon(sc.goal, poly):
            bad(("goal", "position"), list(sc.goal), f"is inside the obstacle [world] {label}",
                "a point in free space")
    body = footprint_world(sc.start[0], sc.start[1], math.radians(sc.heading), params)
    car = (f"{number_text(params.length)} x {number_text(params.width)} cm body (start = "
           "rear-axle midpoint)")
    pose = f"with heading {number_text(sc.heading)} puts the car"
    if body[:, 0].min() < 0 or body[:, 1].min() < 0 or body[:, 0].max() > w \
            or body[:, 1].max() > h:
        bad(("robot", "start"), list(sc.start), f"{pose}'s {car} partly outside the world",
            f"the whole body inside [0, {number_text(w)}] x [0, {number_text(h)}]")
    for label, poly in polys:
        if polygons_overlap(body, poly):
            bad(("robot", "start"), list(sc.start), f"{pose} inside the obstacle [world] "
                f"{label}", f"a pose whose {car} touches no wall or box")
