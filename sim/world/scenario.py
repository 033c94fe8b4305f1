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
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

from .errors import WorldError
from .geometry import (box_corners, point_in_polygon, polygons_overlap,
                       wall_rectangles)
from .robot import RobotParams, footprint_world

__all__ = [
    "TASKS", "BUMP_MODES", "BUILTIN_SCENARIOS", "Wall", "Box", "Scenario",
    "load_scenario", "parse_scenario", "scenario_from_dict", "builtin_names", "make_scenario",
]

#: The tasks a run can have (the paper's experiments, Sec. VI).
TASKS = ("goal_seeking", "cruise", "safety_ensurance")
#: What a bump does: the robot's backward model, the paper's simulator's rewind of
#: 100 control cycles, or nothing (counted only).
BUMP_MODES = ("backward", "rewind", "none")
#: Built-in scenarios, in the order of the paper's Fig. 8 (a)-(d).
BUILTIN_SCENARIOS = ("open_place", "corridor", "simple_workspace", "two_rooms")

DEFAULT_WALL_THICKNESS = 10.0

_TOP_KEYS = {
    "name": "a string",
    "description": "a string",
    "world": "a table [world]",
    "robot": "a table [robot]",
    "goal": "a table [goal]",
    "run": "a table [run]",
    "sensors": "an optional table [sensors]",
}
_REQUIRED = {
    "": ("name", "description", "world", "robot", "goal", "run"),
    "world": ("size",),
    "robot": ("start", "heading"),
    "goal": ("position", "radius"),
    "run": ("task", "max_steps"),
    "sensors": (),
}
_SECTION_KEYS = {
    "world": ("size", "walls", "boxes", "wall_thickness"),
    "robot": ("start", "heading", "phi"),
    "goal": ("position", "radius"),
    "run": ("task", "max_steps", "bump_mode"),
    "sensors": ("noise_sigma", "dropout"),
}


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
        raise WorldError(f"scenario {_show(text)}: not a usable file name "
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
        raise WorldError(f"scenario '{text}' is a directory; allowed: a .toml file or a built-in name")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise WorldError(f"{text}: cannot read the scenario file ({exc.strerror})") from None
    try:
        content = raw.decode("utf-8-sig")      # a byte order mark is allowed
    except UnicodeDecodeError as exc:
        raise WorldError(f"{text}: not a UTF-8 text file (byte {exc.start}); allowed: a TOML "
                         "scenario file") from None
    return parse_scenario(content, source=text)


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
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise WorldError(f"{source}: TOML syntax error: {exc}") from None
    except RecursionError:
        raise WorldError(f"{source}: TOML that this reader cannot take: arrays or tables "
                         "nested too deeply; allowed: a scenario file (docs/world.md)") from None
    except ValueError as exc:      # an integer of more than 4300 digits
        raise WorldError(f"{source}: TOML that this reader cannot take: "
                         f"{str(exc).split(';')[0]}") from None
    return scenario_from_dict(data, source=source)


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
    return _Validator(source).scenario(data)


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


def _show(value, depth=0):
    """A value as TOML-ish text for an error message, kept short (and on one line)."""
    if depth > 5:
        return "..."
    if isinstance(value, str):
        text = repr(value[:80])
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, int) and value.bit_length() > 128:
        text = f"<an integer of {len(str(value))} digits>" if value.bit_length() < 14000 \
            else "<a huge integer>"
    elif isinstance(value, dict):
        items = list(value.items())[:8]
        text = "{" + ", ".join(f"{_key(k)} = {_show(v, depth + 1)}" for k, v in items) + "}"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(_show(v, depth + 1) for v in value[:8]) + "]"
    elif isinstance(value, float) and value.is_integer():
        text = str(int(value))
    else:
        text = str(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _key(key):
    """A TOML key for a message (inside quotes): as is if it is plain, else escaped, and
    shortened."""
    text = str(key)
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(v):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:      # an integer too large for a float
        return False


class _Validator:
    def __init__(self, source):
        self.source = source

    def fail(self, where, message):
        prefix = f"{self.source}: " + (f"{where} " if where else "")
        raise WorldError(prefix + message)

    # -- structure
    def keys(self, table, section):
        allowed = _SECTION_KEYS[section] if section else tuple(_TOP_KEYS)
        where = f"in [{section}]" if section else "at the top level"
        for key in table:
            if key not in allowed:
                self.fail("", f"unknown key '{_key(key)}' {where}; allowed: {', '.join(allowed)}")
        for key in _REQUIRED[section]:
            if key not in table:
                if section:
                    self.fail(f"[{section}]", f"is missing key '{key}'; required: "
                              f"{', '.join(_REQUIRED[section])}")
                self.fail("", f"missing {_TOP_KEYS[key]} ('{key}'); required at the top level: "
                          f"{', '.join(_REQUIRED[''])}")

    def table(self, data, key):
        value = data.get(key, {})
        if not isinstance(value, dict):
            self.fail("", f"'{key}' must be a table [{key}], got {_show(value)}")
        self.keys(value, key)
        return value

    # -- values
    def string(self, value, where):
        if not isinstance(value, str):
            self.fail(where, f"must be a string, got {_show(value)}")
        return value

    def number(self, value, where, lo=None, hi=None, lo_open=False, unit="", cap=None):
        """A finite number within [lo, hi] (``lo_open``: above lo) and at most ``cap``
        (a sanity bound, reported on its own)."""
        if not _is_number(value):
            self.fail(where, f"must be a number{unit}, got {_show(value)}")
        value = float(value)
        if cap is not None and value > cap:
            self.fail(where, f"= {_show(value)} is out of range; allowed: value <= "
                      f"{_show(float(cap))}{unit}")
        bad_lo = lo is not None and (value <= lo if lo_open else value < lo)
        bad_hi = hi is not None and value > hi
        if bad_lo or bad_hi:
            if lo is not None and hi is not None:
                rng = f"{_show(float(lo))} {'<' if lo_open else '<='} value <= {_show(float(hi))}"
            elif lo is not None:
                rng = f"value {'>' if lo_open else '>='} {_show(float(lo))}"
            else:
                rng = f"value <= {_show(float(hi))}"
            self.fail(where, f"= {_show(value)} is out of range; allowed: {rng}{unit}")
        return value

    def integer(self, value, where, lo=1):
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(where, f"must be a whole number >= {lo}, got {_show(value)}")
        if value < lo:
            self.fail(where, f"= {value} is out of range; allowed: a whole number >= {lo}")
        return int(value)

    def point(self, value, where, what="[x, y], two numbers in cm"):
        if (not isinstance(value, list) or len(value) != 2
                or not all(_is_number(v) for v in value)):
            self.fail(where, f"must be {what}, got {_show(value)}")
        if not all(-MAX_CM <= v <= MAX_CM for v in value):
            self.fail(where, f"= {_show(value)} is out of range; allowed: numbers from "
                      f"{_show(-MAX_CM)} to {_show(MAX_CM)} (cm)")
        return (float(value[0]), float(value[1]))

    def choice(self, value, where, allowed):
        if not isinstance(value, str) or value not in allowed:
            self.fail(where, f"= {_show(value)} is not allowed; allowed: {', '.join(allowed)}")
        return value

    # -- the scenario
    def scenario(self, data):
        if not isinstance(data, dict):
            self.fail("", "must be a TOML document (a table)")
        self.keys(data, "")
        name = self.string(data["name"], "name")
        if not name.strip():
            self.fail("name", "must not be empty")
        description = self.string(data["description"], "description")

        world = self.table(data, "world")
        size = self.point(world["size"], "[world] size", "[width, height], two numbers in cm")
        if size[0] <= 0 or size[1] <= 0:
            self.fail("[world] size", f"= {_show(list(size))} is out of range; allowed: "
                      "width > 0 and height > 0 (cm)")
        default_t = DEFAULT_WALL_THICKNESS
        if "wall_thickness" in world:
            default_t = self.number(world["wall_thickness"], "[world] wall_thickness",
                                    lo=0, lo_open=True, cap=MAX_CM, unit=" (cm)")
        walls = self.walls(world.get("walls", []), default_t)
        boxes = self.boxes(world.get("boxes", []))

        robot = self.table(data, "robot")
        start = self.point(robot["start"], "[robot] start")
        heading = self.number(robot["heading"], "[robot] heading", unit=" (degrees)")
        params = RobotParams()
        phi = 0.0
        if "phi" in robot:
            phi = self.number(robot["phi"], "[robot] phi", lo=-params.phi_max, hi=params.phi_max,
                              unit=" (degrees)")

        goal_t = self.table(data, "goal")
        goal = self.point(goal_t["position"], "[goal] position")
        radius = self.number(goal_t["radius"], "[goal] radius", lo=0, lo_open=True, cap=MAX_CM,
                             unit=" (cm)")

        run = self.table(data, "run")
        task = self.choice(run["task"], "[run] task", TASKS)
        max_steps = self.integer(run["max_steps"], "[run] max_steps")
        bump_mode = "backward"
        if "bump_mode" in run:
            bump_mode = self.choice(run["bump_mode"], "[run] bump_mode", BUMP_MODES)

        sensors = self.table(data, "sensors")
        noise = 0.0
        dropout = 0.0
        if "noise_sigma" in sensors:
            noise = self.number(sensors["noise_sigma"], "[sensors] noise_sigma", lo=0, cap=MAX_CM,
                                unit=" (cm)")
        if "dropout" in sensors:
            dropout = self.number(sensors["dropout"], "[sensors] dropout", lo=0, hi=1)
            if dropout >= 1:
                self.fail("[sensors] dropout", "= 1 is out of range; allowed: 0 <= value < 1")

        sc = Scenario(name=name, description=description, size=size, walls=walls, boxes=boxes,
                      start=start, heading=heading, phi=phi, goal=goal, goal_radius=radius,
                      task=task, max_steps=max_steps, bump_mode=bump_mode, noise_sigma=noise,
                      dropout=dropout, sensors_given="sensors" in data, source=self.source)
        self.geometry(sc, params)
        return sc

    def walls(self, value, default_t):
        where = "[world] walls"
        if not isinstance(value, list):
            self.fail(where, f"must be a list of polylines [[x, y], ...], got {_show(value)}")
        out = []
        for i, item in enumerate(value):
            w = f"[world] walls[{i}]"
            thickness = default_t
            if isinstance(item, dict):
                for key in item:
                    if key not in ("points", "thickness"):
                        self.fail("", f"unknown key '{_key(key)}' in {w}; allowed: points, "
                                  "thickness")
                if "points" not in item:
                    self.fail(w, "is missing key 'points'; required: points, optional: thickness")
                if "thickness" in item:
                    thickness = self.number(item["thickness"], f"{w}.thickness", lo=0,
                                            lo_open=True, cap=MAX_CM, unit=" (cm)")
                pts = item["points"]
            else:
                pts = item
            if not isinstance(pts, list) or len(pts) < 2:
                self.fail(w, "must be a polyline of at least two [x, y] points (cm), "
                          f"got {_show(pts)}")
            points = tuple(self.point(p, f"{w}[{j}]") for j, p in enumerate(pts))
            for j in range(len(points) - 1):
                if points[j] == points[j + 1]:
                    self.fail(f"{w}[{j + 1}]", f"repeats the point {_show(list(points[j]))}; "
                              "allowed: consecutive points that differ")
            out.append(Wall(points=points, thickness=thickness))
        return tuple(out)

    def boxes(self, value):
        where = "[world] boxes"
        if not isinstance(value, list):
            self.fail(where, "must be a list of tables { center = [x, y], size = [w, h], "
                      f"angle = 0 }}, got {_show(value)}")
        out = []
        for i, item in enumerate(value):
            w = f"[world] boxes[{i}]"
            if not isinstance(item, dict):
                self.fail(w, "must be a table { center = [x, y], size = [w, h], angle = 0 }, "
                          f"got {_show(item)}")
            for key in item:
                if key not in ("center", "size", "angle"):
                    self.fail("", f"unknown key '{_key(key)}' in {w}; allowed: center, size, "
                              "angle")
            for key in ("center", "size"):
                if key not in item:
                    self.fail(w, f"is missing key '{key}'; required: center, size; optional: angle")
            center = self.point(item["center"], f"{w}.center")
            size = self.point(item["size"], f"{w}.size", "[width, height], two numbers in cm")
            if size[0] <= 0 or size[1] <= 0:
                self.fail(f"{w}.size", f"= {_show(list(size))} is out of range; allowed: "
                          "width > 0 and height > 0 (cm)")
            angle = 0.0
            if "angle" in item:
                angle = self.number(item["angle"], f"{w}.angle", unit=" (degrees)")
            out.append(Box(center=center, size=size, angle=angle))
        return tuple(out)

    def geometry(self, sc, params):
        w, h = sc.size
        gx, gy = sc.goal
        if not (0 < gx < w and 0 < gy < h):
            self.fail("[goal] position", f"= {_show(list(sc.goal))} is outside the world; allowed: "
                      f"0 < x < {_show(w)} and 0 < y < {_show(h)} ([world] size)")
        polys = sc.obstacle_polygons()
        for label, poly in polys:
            if point_in_polygon(sc.goal, poly):
                self.fail("[goal] position", f"= {_show(list(sc.goal))} is inside the obstacle "
                          f"[world] {label}; allowed: a point in free space")
        body = footprint_world(sc.start[0], sc.start[1], math.radians(sc.heading), params)
        pose = f"= {_show(list(sc.start))} with heading {_show(sc.heading)}"
        if body[:, 0].min() < 0 or body[:, 1].min() < 0 or body[:, 0].max() > w \
                or body[:, 1].max() > h:
            self.fail("[robot] start", f"{pose} puts the car's {_show(params.length)} x "
                      f"{_show(params.width)} cm body (start = rear-axle midpoint) partly outside "
                      f"the world; allowed: the whole body inside [0, {_show(w)}] x [0, {_show(h)}]")
        for label, poly in polys:
            if polygons_overlap(body, poly):
                self.fail("[robot] start", f"{pose} puts the car inside the obstacle [world] "
                          f"{label}; allowed: a pose whose {_show(params.length)} x "
                          f"{_show(params.width)} cm body (start = rear-axle midpoint) touches no "
                          "wall or box")


