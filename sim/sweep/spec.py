"""The sweep file: what ``mba sweep SWEEP.toml`` runs, read, checked and expanded.

A sweep file is TOML (``docs/sweeps.md``; ``sweeps/*.toml`` are examples)::

    [sweep]
    description = "..."
    seeds = 10                    # training seeds 0..9, or a list: [0, 4, 7]
    starts = 10                   # protocol starts per trained agent (per test map of a family)
    policies = ["arm"]            # arm, untrained, grid:G, reference
    backends = ["model"]          # model, icarus, verilator: where the evaluation runs
    learning = [true, false]      # evaluate with learning on, off, or both
    config = "agent.toml"         # base agent configuration (default: built in)

    [protocol]                    # optional: the protocol's worlds (sim/evaluate.py)
    start_jitter = [15.0, 8.0]    # cm, degrees
    noise_sigma = 2.0             # cm
    dropout = 0.02

    [[scenario]]                  # one table per scenario:
    name = "open_place"           #   a built-in,
    # file = "maps/x.toml"        #   or a scenario file (relative to the sweep file),
    # family = "rooms"            #   or generated maps of a family:
    # train_maps = [0, 20]        #     train on a mix of map seeds 0..19,
    # test_maps = [1000, 1100]    #     evaluate on seeds 1000..1099 (never trained on)
    episodes = 10                 # training episodes

    [grid]                        # every combination of these values ...
    "learning.t_min" = [0.03, 0.05]
    episodes = [0, 5, 10]

    [[point]]                     # ... and/or points one by one
    "senses.rho1" = 120.0

A point's keys are ``episodes`` (training episodes, in place of the scenarios' own)
and paths into the agent configuration (``firmware/config.py``): ``senses.KEY``,
``learning.KEY`` and ``modules.NAME.KEY``; the decoder shape is ``learning.neurons``,
``learning.lanes``, ``learning.width`` (or per module). Every point is checked by
building its configuration: a mistake is one error naming the file, the point and
the key.

:func:`load_sweep` returns a :class:`Sweep`; :meth:`Sweep.runs` its runs, one per
(scenario, policy, point, seed, backend), each naming the training it needs
(:class:`Training`: runs that differ only in their backend, and ``untrained`` and
``arm`` at 0 episodes, share one; a training of E episodes goes on from the sweep's
training of the next fewer episodes with the same key, which gives the same agent,
``sim/train.py``). :attr:`Sweep.digest` identifies the sweep's content (not its
comments or description) and the files it names.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field

from firmware.config import AgentConfig, config_from_dict, load_config
from firmware.declaration import BUILTIN_AGENTS, load_declaration, paper_declaration
from hdl.contract.errors import MbaError
from hdl.contract.validation import (Allowed, Table, parse_toml, read_text, said, show,
                                     validate)
from ..cosim.backends import GRID_CELLS_PATTERN, grid_config, parse_decoder
from ..evaluate import Protocol, policy_decoder
from ..maps import FAMILIES
from ..world.errors import WorldError
from ..world.scenario import builtin_names, load_scenario

__all__ = ["Sweep", "ScenarioEntry", "Run", "Training", "load_sweep", "parse_sweep",
           "SWEEP_KEYS", "POINT_SECTIONS", "SweepFile"]

#: Where a run's evaluation may go: the model here, or the RTL under cocotb in
#: lockstep with it (``sim.evaluate.evaluate_starts``; the Amaranth simulator, too slow
#: for whole episodes by the hundred, is left to ``mba run``).
SWEEP_BACKENDS = ("model", "icarus", "verilator")
#: Keys of the [sweep] table and what each takes.
SWEEP_KEYS = {
    "description": "a string",
    "seeds": "an integer 1..10000 (seeds 0..N-1) or a list of distinct integers 0..2**63-1",
    "starts": "an integer 1..10000",
    "policies": "a list of arm, untrained, grid:G, reference",
    "backends": "a list of model, icarus, verilator",
    "learning": "a list of true (learning on) and false (off)",
    "config": "a path to an agent configuration file (.toml)",
    "agent": f"a built-in agent declaration ({', '.join(BUILTIN_AGENTS)}) or a path to an "
             "agent declaration file (.toml)",
}
PROTOCOL_KEYS = {"start_jitter": "[cm, degrees], both >= 0",
                 "noise_sigma": "a number >= 0 (cm)", "dropout": "a number in [0, 1)"}
SCENARIO_KEYS = ("name", "file", "family", "train_maps", "test_maps", "episodes", "starts")
#: Sections of the agent configuration a point may set (``episodes`` besides).
POINT_SECTIONS = ("senses", "learning", "modules")
#: Most seeds, starts, maps of a family or grid points a sweep may name, and most runs.
MAX_COUNT = 10_000
MAX_RUNS = 1_000_000
MAX_EPISODES = 1_000_000
#: Policies without a decoder (the oracle); the fixed grids have no RTL either: both
#: run on the model backend only, whatever ``backends`` says.
MODEL_ONLY = ("reference",)
#: A policy of the sweep file's ``policies``.
POLICY_PATTERN = rf"^(arm|untrained|reference|grid:{GRID_CELLS_PATTERN})$"


def _is_int(v, low=0):
    return isinstance(v, int) and not isinstance(v, bool) and v >= low


def _distinct(values):
    if len({json.dumps(v, sort_keys=True, default=str) for v in values}) != len(values):
        raise ValueError("repeated values")
    return values


def _no_default(schema):
    schema.pop("default", None)


def _optional(description=None):
    return Field(None, json_schema_extra=_no_default, description=description)


def _list(item, allowed, low=1, high=MAX_COUNT):
    """A list of ``item``, distinct, ``low`` to ``high`` long."""
    return Annotated[list[item], Field(min_length=low, max_length=high,
                                       json_schema_extra={"uniqueItems": True}),
                     AfterValidator(_distinct), Allowed(allowed)]


Count = Annotated[int, Field(ge=1, le=MAX_COUNT)]
Seed = Annotated[int, Field(ge=0, lt=2 ** 63)]
MapRange = Annotated[list[Seed], Field(min_length=2, max_length=2),
                     Allowed(f"[first, end]: map seeds first..end-1, 0 <= first < end, at most "
                             f"{MAX_COUNT} maps")]
Episodes = Annotated[int, Field(ge=0, le=MAX_EPISODES),
                     Allowed(f"an integer 0..{MAX_EPISODES} (training episodes)")]


class SweepTable(Table):
    """[sweep]: what every run shares."""

    description: str = ""
    """One line about the sweep (not in its digest)."""
    seeds: Annotated[Count | _list(Seed, ""), Allowed(SWEEP_KEYS["seeds"])] = 10
    """Training seeds: N for seeds 0..N-1, or a list of distinct seeds."""
    starts: Annotated[Count, Allowed(SWEEP_KEYS["starts"])] = 10
    """Protocol starts per trained agent (per test map of a family)."""
    policies: _list(Annotated[str, Field(pattern=POLICY_PATTERN)],
                    SWEEP_KEYS["policies"] + " (distinct, not empty)") = ["arm"]
    """arm, untrained, grid:G (a fixed grid of G regions per input) or reference."""
    backends: _list(Literal[SWEEP_BACKENDS], SWEEP_KEYS["backends"] + " (distinct, not empty)") \
        = ["model"]
    """Where the evaluation runs: model, icarus, verilator."""
    learning: _list(bool, SWEEP_KEYS["learning"] + " (distinct, not empty)", high=2) = \
        [True, False]
    """Evaluate with learning on (true), off (false), or both."""
    config: Annotated[str, Allowed(SWEEP_KEYS["config"])] = _optional()
    """Base agent configuration, relative to the sweep file (default: built in)."""
    agent: Annotated[str, Allowed(SWEEP_KEYS["agent"])] = _optional()
    """The agent every run trains: a built-in declaration or a file (default mba)."""


class ProtocolTable(Table):
    """[protocol]: the protocol's worlds (sim/evaluate.py)."""

    start_jitter: Annotated[list[Annotated[float, Field(ge=0)]], Field(min_length=2, max_length=2),
                            Allowed(PROTOCOL_KEYS["start_jitter"])] = _optional()
    """Start jitter [cm, degrees]."""
    noise_sigma: Annotated[float, Field(ge=0), Allowed(PROTOCOL_KEYS["noise_sigma"])] = \
        _optional()
    """Range-finder noise, cm (where a scenario has no [sensors] table)."""
    dropout: Annotated[float, Field(ge=0, lt=1), Allowed(PROTOCOL_KEYS["dropout"])] = \
        _optional()
    """Range-finder dropout probability."""


class ScenarioTable(Table):
    """[[scenario]]: a built-in (name), a scenario file (file) or a family of maps."""

    name: Annotated[Literal[tuple(builtin_names())],
                    Allowed(f"a built-in: {', '.join(builtin_names())}")] = _optional()
    """A built-in scenario."""
    file: Annotated[str, Allowed("a path to a scenario file (.toml)")] = _optional()
    """A scenario file, relative to the sweep file."""
    family: Annotated[Literal[tuple(FAMILIES)], Allowed(", ".join(FAMILIES))] = _optional()
    """A family of generated maps."""
    train_maps: MapRange = _optional()
    """A family's map seeds to train on: [first, end]."""
    test_maps: MapRange = _optional()
    """A family's map seeds to evaluate on, never trained on: [first, end]."""
    episodes: Episodes
    """Training episodes."""
    starts: Annotated[Count, Allowed(f"an integer 1..{MAX_COUNT}")] = _optional()
    """Protocol starts per evaluation scenario (default: [sweep] starts)."""


_POINT_KEYS = r"^(episodes|(senses|learning)\.[^.]+|modules\.[^.]+\.[^.]+)$"


class SweepFile(Table):
    """A sweep file: what ``mba sweep`` runs (docs/sweeps.md)."""

    sweep: SweepTable = SweepTable()
    """What every run shares."""
    protocol: ProtocolTable = ProtocolTable()
    """The protocol's worlds."""
    scenario: Annotated[list[ScenarioTable], Field(min_length=1),
                        Allowed("one or more, each with name, file or family, and episodes")]
    """One table per scenario."""
    grid: Annotated[dict[str, list[Any]], Allowed("a table [grid] of key = [values]"),
                    Field(json_schema_extra={"propertyNames": {"pattern": _POINT_KEYS},
                                             "additionalProperties": {"type": "array",
                                                                      "minItems": 1}})] = {}
    """Every combination of these values: episodes, senses.KEY, learning.KEY,
    modules.NAME.KEY."""
    point: Annotated[list[dict[str, Any]], Allowed("tables [[point]] of key = value"),
                     Field(json_schema_extra={"items": {
                         "type": "object", "propertyNames": {"pattern": _POINT_KEYS}}})] = []
    """Points one by one."""


@dataclass(frozen=True)
class ScenarioEntry:
    """One ``[[scenario]]`` table.

    Attributes
    ----------
    id : str
        Its name in run ids and tables (the built-in's name, the file's stem, the family).
    kind : {"builtin", "file", "family"}
    spec : str
        The built-in name, the resolved file path, or the family.
    episodes : int
        Training episodes (a point's ``episodes`` takes precedence).
    train_maps, test_maps : tuple of int
        Map seeds of a family (empty otherwise).
    starts : int or None
        Protocol starts per evaluation scenario, per test map of a family (default:
        the sweep's ``starts``).
    sha256 : str
        The file's content digest (files only).
    """

    id: str
    kind: str
    spec: str
    episodes: int
    train_maps: tuple = ()
    test_maps: tuple = ()
    starts: int | None = None
    sha256: str = ""

    def scenario(self):
        """The scenario of a built-in or file entry (a family has maps instead)."""
        return load_scenario(self.spec)


@dataclass(frozen=True)
class Training:
    """A training a run needs: same key, same agent.

    ``key`` hashes everything the trained agent depends on but the episodes (maps,
    decoder, configuration, seed, the protocol's worlds); ``episodes`` says how long."""

    key: str
    episodes: int
    scenario: ScenarioEntry
    decoder: str | None
    point: int
    seed: int

    @property
    def id(self):
        return f"{self.key}-e{self.episodes}"


@dataclass(frozen=True)
class Run:
    """One run of the sweep: train (or reuse) an agent, evaluate it under the protocol.

    ``points`` are the grid points the run stands for: runs that would give the same
    records (same scenario, policy, backend, seed and trained agent: the oracle at
    every point, the untrained agent at every ``episodes``) are one run, listed under
    the first of them (``point``)."""

    id: str
    scenario: ScenarioEntry
    policy: str
    backend: str
    point: int
    seed: int
    episodes: int
    training: Training | None
    points: tuple = ()

    def params(self, sweep):
        """The run's parameters as table columns: the swept keys by name, each with
        its value at the run's points ("" where they differ: the key does not matter
        to this run)."""
        p = {"run_id": self.id, "scenario": self.scenario.id, "policy": self.policy,
             "backend": self.backend, "point": self.point, "seed": self.seed,
             "episodes": self.episodes}
        for key in sweep.swept:
            if key != "episodes":
                vals = {json.dumps(sweep.value(key, k), default=str) for k in self.points}
                p[key] = sweep.value(key, self.point) if len(vals) == 1 else ""
        return p


@dataclass(frozen=True)
class Sweep:
    """A parsed, checked sweep file (module docstring)."""

    source: str
    description: str
    seeds: tuple
    starts: int
    policies: tuple
    backends: tuple
    learning: tuple
    protocol: Protocol
    base: dict                    # the base agent configuration, as a dict
    scenarios: tuple
    points: tuple                 # one dict of overrides per point
    configs: tuple = field(repr=False, default=())   # AgentConfig per point
    swept: tuple = ()             # the keys that vary between points, in file order
    digest: str = ""
    text: str = field(repr=False, default="")        # the file as read
    agent: object = field(repr=False, default=None)  # the Declaration every run trains

    @property
    def name(self):
        return Path(self.source).stem

    def value(self, key, point):
        """The value of configuration path ``key`` at ``point`` (set there, or the
        base configuration's; a module's key falls back to the [learning] value)."""
        if key in self.points[point]:
            return self.points[point][key]
        if key == "episodes":
            return None
        parts = key.split(".")
        cfg = self.configs[point]
        if parts[0] == "modules":
            return cfg.module_keys(parts[1]).get(parts[2], cfg.modules.get(parts[1], {})
                                                 .get(parts[2]))
        d = cfg.to_dict()
        for part in parts:
            if not isinstance(d, dict) or part not in d:
                return None
            d = d[part]
        return d

    def episodes(self, entry, point):
        return self.points[point].get("episodes", entry.episodes)

    def starts_of(self, entry):
        """Protocol starts per evaluation scenario (per test map of a family)."""
        return entry.starts or self.starts

    def runs(self):
        """Every run, in a fixed order: scenario, policy, point, seed, backend."""
        out, same = [], {}
        for sc in self.scenarios:
            for policy in self.policies:
                decoder = policy_decoder(policy)
                backends = ("model",) if (policy in MODEL_ONLY or decoder is not None) \
                    else self.backends
                for k in range(len(self.points)):
                    episodes = self.episodes(sc, k)
                    for seed in self.seeds:
                        tr = None
                        if policy != "reference":
                            tr = Training(self._train_key(sc, decoder, k, seed),
                                          0 if policy == "untrained" else episodes,
                                          sc, decoder, k, seed)
                        for backend in backends:
                            ident = (sc.id, policy, backend, seed, tr and tr.id)
                            if ident in same:
                                same[ident].append(k)
                                continue
                            same[ident] = [k]
                            rid = (f"{sc.id}.{policy.replace(':', '')}.{backend}.p{k}"
                                   f".s{seed}")
                            out.append((ident, Run(rid, sc, policy, backend, k, seed,
                                                   0 if policy in ("untrained", "reference")
                                                   else episodes, tr)))
        return [replace(r, points=tuple(same[ident])) for ident, r in out]

    def chains(self, runs=None):
        """Training key -> the episode counts the sweep trains it to."""
        chains = {}
        for r in runs if runs is not None else self.runs():
            if r.training is not None:
                chains.setdefault(r.training.key, set()).add(r.training.episodes)
        return chains

    def plan(self):
        """What the sweep will do, counted: runs, trainings (distinct), training
        episodes (chained trainings counted once), evaluation episodes, maps."""
        runs = self.runs()
        chains = self.chains(runs)
        evals = 0
        for r in runs:
            sc = r.scenario
            maps = len(sc.test_maps) if sc.kind == "family" else 1
            evals += self.starts_of(sc) * maps * (1 if r.policy == "reference"
                                                  else len(self.learning))
        maps = {(e.spec, m) for e in self.scenarios if e.kind == "family"
                for m in e.train_maps + e.test_maps}
        return {"runs": len(runs), "trainings": sum(len(v) for v in chains.values()),
                "training_episodes": sum(max(v) for v in chains.values()),
                "evaluation_episodes": evals, "generated_maps": len(maps)}

    def _train_key(self, sc, decoder, point, seed):
        p = self.protocol
        what = {"scenario": [sc.kind, sc.spec if sc.kind != "file" else "", sc.sha256,
                             list(sc.train_maps)],
                "decoder": decoder, "config": self.configs[point].to_dict(), "seed": seed,
                **({} if self.agent == paper_declaration() else {"agent": self.agent.digest}),
                "protocol": [list(p.start_jitter), p.noise_sigma, p.dropout]}
        return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:16]


# ------------------------------------------------------------------------- reading
def _check_modules(cfg, agent):
    """Every ``[modules.NAME]`` of ``cfg`` names a module of the agent, and each
    module's decoder shape and ranges resolve (the errors name ``cfg.source``)."""
    cfg.module_configs(agent.modules, agent.name)


def _canonical(value):
    """Bytes that identify ``value``: JSON with sorted keys (dates and times as text).
    (TOML integers of over 4300 digits, which ``str`` refuses, never get here: the
    reader refuses them.)"""
    return json.dumps(value, sort_keys=True, default=str).encode()


def load_sweep(path, agent=None):
    """Read and check a sweep file; returns a :class:`Sweep`. ``agent`` (``mba sweep
    --agent``): a declaration in place of the file's ``[sweep] agent``."""
    p = Path(path)
    if not p.is_file():
        raise MbaError(f"sweep file {path}: no such file; allowed: a sweep file (.toml, "
                       "docs/sweeps.md)")
    return parse_sweep(read_text(p, "sweep", MbaError), source=str(path),
                       base_dir=p.resolve().parent, agent=agent)


def parse_sweep(text, source="<string>", base_dir=".", agent=None):
    """Parse and check sweep TOML ``text``; paths in it are relative to ``base_dir``
    (``agent``: see :func:`load_sweep`)."""
    data = parse_toml(text, source, "sweep", MbaError)
    try:
        return _Reader(source, Path(base_dir), text, agent).sweep(data)
    except RecursionError:
        raise MbaError(f"{source}: values nested too deeply; allowed: a sweep file "
                       "(docs/sweeps.md)") from None


class _Reader:
    def __init__(self, source, base_dir, text="", agent=None):
        self.text = text
        self.agent_override = agent
        self.src = source
        self.base_dir = base_dir
        self.files = {}                 # path as written -> sha256 (in the digest)

    def error(self, where, value, allowed):
        return MbaError(f"{self.src}: {said(where, value, allowed)}")

    def sweep(self, data):
        f = validate(SweepFile, data, self.src, MbaError)
        sw = f.sweep
        seeds = tuple(range(sw.seeds)) if isinstance(sw.seeds, int) else tuple(sw.seeds)
        self.agent = self.declaration(sw.agent)
        base_cfg = AgentConfig()
        if sw.config is not None:
            base_cfg = load_config(self.path(sw.config, "[sweep] config"))
            _check_modules(base_cfg, self.agent)
        kw = f.protocol.model_dump(exclude_unset=True)
        if "start_jitter" in kw:
            kw["start_jitter"] = tuple(kw["start_jitter"])
        protocol = Protocol(seeds=len(seeds), starts=sw.starts, **kw)
        scenarios = self.scenarios(data["scenario"])
        points, swept = self.points(data.get("grid", {}), data.get("point", []))
        base = base_cfg.to_dict()
        policies, backends = tuple(sw.policies), tuple(sw.backends)
        n = len(scenarios) * len(policies) * len(points) * len(seeds) * len(backends)
        if n > MAX_RUNS:
            raise MbaError(f"{self.src}: {n} runs (scenarios x policies x points x seeds x "
                           f"backends); allowed: at most {MAX_RUNS} in one sweep")
        configs = tuple(self.config(base, pt, k, policies) for k, pt in enumerate(points))
        canon = {k: v for k, v in data.items() if k not in ("grid", "point")}
        canon["sweep"] = {k: v for k, v in data.get("sweep", {}).items()
                          if k not in ("description", "agent")}
        if self.agent != paper_declaration():     # the paper's: the digests of before
            canon["agent"] = self.agent.digest
        # the points in their order (a grid's keys in the file's order make them)
        canon["points"] = [list(p.items()) for p in points]
        digest = hashlib.sha256(_canonical({"sweep": canon, "files": self.files})).hexdigest()
        return Sweep(self.src, sw.description, seeds, sw.starts, policies, backends,
                     tuple(sw.learning), protocol, base, scenarios, points, configs, swept,
                     digest[:16], self.text, self.agent)

    def declaration(self, value):
        """The agent every run trains: ``--agent``, else [sweep] agent, else the paper's."""
        if self.agent_override is not None:
            return load_declaration(self.agent_override)
        if value is None:
            return paper_declaration()
        if value in BUILTIN_AGENTS:
            return load_declaration(value)
        return load_declaration(self.path(value, "[sweep] agent", record=False))

    def path(self, text, where, record=True):
        """The file ``text`` names, relative to the sweep file; ``record``: its bytes
        count in the digest (an agent declaration counts by its own digest)."""
        p = Path(text)
        if not p.is_absolute():
            p = self.base_dir / p
        if not p.is_file():
            raise MbaError(f"{self.src}: {where} = {show(text)}: no such file (looked "
                           f"for {p}); allowed: a path relative to the sweep file")
        if record:
            self.files[text] = hashlib.sha256(p.read_bytes()).hexdigest()
        return p

    def scenarios(self, tables):
        """The validated ``[[scenario]]`` tables as entries; what needs more than one key
        or the files is checked here."""
        out = []
        for i, t in enumerate(tables):
            where = ScenarioTable.label("scenario", i, t)
            kinds = [k for k in ("name", "file", "family") if k in t]
            if len(kinds) != 1:
                raise MbaError(f"{self.src}: {where} names {' and '.join(kinds) or 'nothing'}; "
                               "allowed: exactly one of name (a built-in), file, family")
            kind = kinds[0]
            v = t[kind]
            ep, starts = t["episodes"], t.get("starts")
            if kind != "family" and ("train_maps" in t or "test_maps" in t):
                raise MbaError(f"{self.src}: {where}: train_maps and test_maps belong to a "
                               "family of generated maps; allowed here: name or file, "
                               "episodes, starts")
            if kind == "name":
                load_scenario(v)
                out.append(ScenarioEntry(v, "builtin", v, ep, starts=starts))
            elif kind == "file":
                path = self.path(v, f"{where}: file")
                try:
                    load_scenario(path)
                except WorldError as exc:
                    raise MbaError(f"{self.src}: {where}: file: {exc}") from None
                out.append(ScenarioEntry(path.stem, "file", str(path), ep, starts=starts,
                                         sha256=self.files[v]))
            else:
                tr = self.maps(f"{where}: train_maps", t.get("train_maps"))
                te = self.maps(f"{where}: test_maps", t.get("test_maps"))
                if set(tr) & set(te):
                    raise MbaError(f"{self.src}: {where}: train_maps and test_maps overlap "
                                   f"(seeds {sorted(set(tr) & set(te))[:5]}); allowed: "
                                   "disjoint ranges, so the test maps are unseen")
                out.append(ScenarioEntry(v, "family", v, ep, tr, te, starts))
        ids = [e.id for e in out]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise MbaError(f"{self.src}: scenario {dup[0]} is named twice; allowed: each "
                           "scenario once")
        return tuple(out)

    def maps(self, where, v):
        if v is not None and v[0] < v[1] <= v[0] + MAX_COUNT:
            return tuple(range(v[0], v[1]))
        raise self.error(where, v, f"[first, end]: map seeds first..end-1, 0 <= first < end, "
                                   f"at most {MAX_COUNT} maps")

    def points(self, grid, listed):
        for key, values in grid.items():
            self.point_key(f"[grid] {show(key)}", key)
            if not (isinstance(values, list) and values):
                raise self.error(f"[grid] {key}", values, "a list of one or more values")
            if len({json.dumps(v, sort_keys=True, default=str) for v in values}) != len(values):
                raise self.error(f"[grid] {key}", values, "distinct values")
        size = (math.prod(len(v) for v in grid.values()) if grid else 0) + len(listed)
        if size > MAX_COUNT:
            raise MbaError(f"{self.src}: {size} points in [grid] and [[point]]; allowed: at most "
                           f"{MAX_COUNT}")
        combos = [dict(zip(grid, vals)) for vals in itertools.product(*grid.values())] \
            if grid else []
        for i, pt in enumerate(listed):
            for key in pt:
                self.point_key(f"[[point]] number {i + 1} {show(key)}", key)
        points = combos + [dict(p) for p in listed]
        if not points:
            points = [{}]
        canon = [json.dumps(p, sort_keys=True, default=str) for p in points]
        for i, c in enumerate(canon):
            if canon.index(c) != i:
                raise MbaError(f"{self.src}: point {i} repeats point {canon.index(c)} "
                               f"({c}); allowed: distinct points")
        keys = []
        for p in points:
            keys += [k for k in p if k not in keys]
        def values(k):
            return {json.dumps(p.get(k), sort_keys=True, default=str) for p in points}
        swept = tuple(k for k in keys
                      if len(values(k)) > 1 or any(k not in p for p in points))
        return tuple(points), swept

    def point_key(self, where, key):
        head = key.split(".")[0]
        if key == "episodes":
            return
        if head not in POINT_SECTIONS or len(key.split(".")) not in (2, 3) or \
                (head == "modules") != (len(key.split(".")) == 3):
            raise MbaError(f"{self.src}: {where}: unknown key; allowed: episodes, senses.KEY, "
                           "learning.KEY, modules.NAME.KEY (firmware/config.py)")

    def config(self, base, point, k, policies=()):
        d = json.loads(json.dumps(base))             # a deep copy
        for key, value in point.items():
            if key == "episodes":
                if not _is_int(value) or value > MAX_EPISODES:
                    raise self.error(f"point {k} episodes", value, f"an integer 0..{MAX_EPISODES}")
                continue
            parts = key.split(".")
            t = d
            for part in parts[:-1]:         # point_key allowed only senses/learning/modules
                t = t.setdefault(part, {})
            t[parts[-1]] = value
        source = f"{self.src} point {k} {json.dumps(point, default=str)}"
        cfg = config_from_dict(d, source=source)
        _check_modules(cfg, self.agent)
        for policy in policies:                 # a fixed grid resizes every decoder
            cells = parse_decoder(policy_decoder(policy))
            if cells is not None:
                try:
                    _check_modules(grid_config(cfg, cells, self.agent), self.agent)
                except MbaError as exc:
                    raise MbaError(f"{source}: policy {policy}: {exc}") from None
        return cfg
