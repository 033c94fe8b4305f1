"""The firmware's configuration: every learning parameter, settable from a TOML file.

Layout of a configuration file (``configs/default.toml`` is the built-in defaults,
written out; ``docs/firmware.md`` says how each value was chosen)::

    seed = 0                      # exploration noise; decoder LFSR seeds derive from it

    [senses]                      # the modules' input and reward functions (docs/paper.md 7-8)
    rho1 = 100.0                  # cruise's dangerous distance, eq. (17), cm
    ...

    [learning]                    # every module, unless its own table overrides a key
    beta = 0.1                    # critic rate, eq. (8)
    ...

    [modules.goal_seeking]        # per module: any [learning] key, and
    neurons = 128
    ranges = [[-90, 90], [-40, 40]]   # raw range of each decoder input (normaliser)
    lfsr_seed = 4660                  # optional: the decoder's LFSR seed

Every key is optional; a missing key takes the built-in default. An unknown key, a
value of the wrong type or out of range raises :class:`~hdl.contract.errors.MbaError` with one
line naming the file and the key. The file is UTF-8 (a byte order mark is allowed);
``docs/inputs.md`` lists what is accepted.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Annotated

from pydantic import AfterValidator, Field, create_model

from hdl.contract.params import DecoderParams, LearningParams
from hdl.contract.errors import MbaError
from hdl.contract.validation import (Allowed, Table, Unit, mistake, parse_toml, read_text,
                                     show, show_key, validate, where)

__all__ = ["Senses", "Learner", "ModuleConfig", "AgentConfig", "load_config",
           "parse_config", "config_from_dict", "LEARNING_KEYS", "default_config",
           "ConfigFile", "Ranges", "ModuleLearning", "check_arm", "set_keys"]


Cm = Annotated[float, Field(ge=0), Unit("cm")]
Degrees = Annotated[float, Field(ge=0), Unit("degrees")]
Weight = Annotated[float, Field(ge=0, le=1)]
Rate = Annotated[float, Field(gt=0, le=1)]
Unit01 = Annotated[float, Field(ge=0, le=1)]
Positive = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]
Int64 = Annotated[int, Field(ge=-2 ** 63, lt=2 ** 63)]


def _zero_or_one(value):
    if value not in (0, 1):
        raise ValueError("u_zero is 0 or 1")
    return value


class Senses(Table):
    """[senses]: constants of the modules' input and reward functions (docs/paper.md,
    sections 7-8)."""

    rho1: Cm = 100.0
    """Cruise's dangerous distance of eq. (17), cm (Sec. V-A and VI-B: 100)."""
    rho2: Cm = 150.0
    """Safety ensurance's dangerous distance of eq. (20), cm."""
    clear_c: Cm = 300.0
    """No obstacle in front (Table I): URF C reads above this, cm."""
    clear_bd: Cm = 250.0
    """No obstacle in front (Table I): URFs B and D read above this, cm."""
    vacancy_a: Weight = 0.7
    """The weight a of LeftVacancy / RightVacancy (Sec. IV-C), 0 to 1."""
    vacancy_b: Weight = 0.5
    """The weight b of LeftVacancy / RightVacancy (Sec. IV-C), 0 to 1."""
    theta_tolerance: Degrees = 2.0
    """The primitives' reward is 0 when |theta| is below this, degrees (Sec. IV-A)."""
    eps_tolerance: NonNeg = 0.2
    """The compositions' reward is 0 when eps is below this (Sec. V-A)."""
    alpha_clip: Degrees = 90.0
    """Goal seeking's input alpha is clipped to +- this many degrees."""
    u_zero: Annotated[float, AfterValidator(_zero_or_one), Allowed("0 or 1"),
                      Field(json_schema_extra={"enum": [0, 1]})] = 1.0
    """u(0), the unit step at 0 in the reward rules: 0 or 1 (docs/firmware.md, learning
    pitfall 5)."""
    bump_penalty: NonNeg = 0.0
    """The reward of a bump: every module in its trial learns the transition into a bump
    with r = -bump_penalty (0: the paper's rules alone, the bump teaches nothing)."""


@dataclass(frozen=True)
class Learner:
    """The critic's and the actor's constants (eqs. 5-11).

    Attributes
    ----------
    beta : float
        Critic rate, eq. (8).
    lam : float
        Critic trace decay lambda, eq. (9) (TOML key ``lambda``).
    discount : float
        Discount gamma of eq. (5) (the paper's second gamma).
    actor_rate : float
        Actor rate alpha of eq. (11) (the paper's second alpha).
    delta : float
        Actor trace decay, eq. (11).
    noise : float
        Standard deviation of the Gaussian exploration noise of eq. (10).
    tie_noise : float
        Standard deviation of the noise when exploration is off: only breaks
        sign(0) ties of untrained neurons (docs/firmware.md, learning pitfall 4).
    actor_limit : float
        Actor weights stay within +-this after eq. (11) (beyond the paper); 0: no limit.
    """

    beta: float = 0.1
    lam: float = 0.8
    discount: float = 0.5
    actor_rate: float = 10.0
    delta: float = 0.5
    noise: float = 1.0
    tie_noise: float = 1e-6
    actor_limit: float = 1000.0


#: Keys of a [learning] or [modules.NAME] table: name -> (section of the module config
#: it sets, attribute, type in the file, what it is).
_LEARNING = {
    # critic and actor
    "beta": ("learner", "beta", Rate, "Critic rate, eq. (8)."),
    "lambda": ("learner", "lam", Unit01, "Critic trace decay lambda, eq. (9)."),
    "discount": ("learner", "discount", Unit01, "Discount gamma of eq. (5)."),
    "actor_rate": ("learner", "actor_rate", Positive, "Actor rate alpha of eq. (11)."),
    "delta": ("learner", "delta", Unit01, "Actor trace decay, eq. (11)."),
    "noise": ("learner", "noise", NonNeg, "Standard deviation of the exploration noise, "
              "eq. (10)."),
    "tie_noise": ("learner", "tie_noise", NonNeg, "Noise when exploration is off: breaks "
                  "sign(0) ties of untrained neurons."),
    "actor_limit": ("learner", "actor_limit", NonNeg, "Actor weights stay within +- this "
                    "(0: no limit)."),
    # ARM decoder registers
    "t_ini": ("arm", "t_ini", float, "T_ini, threshold of a new neuron (normalised L1 units)."),
    "t_min": ("arm", "t_min", float, "T_min, threshold floor of eqs. (2), (3) (normalised "
              "L1 units)."),
    "pr_min": ("arm", "pr_min", float, "Pr_min, pruning-rate floor of step 5, in [0, 1]."),
    "arm_alpha": ("arm", "alpha", float, "Centre rate of eq. (1), a power of two in (0, 1]."),
    "arm_gamma": ("arm", "gamma", float, "Threshold decay of eqs. (2), (3), a power of two "
                  "in (0, 1]."),
    "arm_eta": ("arm", "eta", float, "Pruning-rate decay of step 5, a power of two in (0, 1]."),
    "prune_at": ("arm", "prune_at", Int64, "Prune only with at least this many neurons in use."),
    # decoder shape
    "neurons": ("shape", "neurons", Int64, "N, neurons in the decoder's memory (2..1024)."),
    "width": ("shape", "width", Int64, "W, bits of a normalised input."),
    "lanes": ("shape", "lanes", Int64, "L, neurons compared per cycle (a power of two)."),
    "centre_frac": ("shape", "centre_frac", Int64, "F_C, centre fraction bits below the "
                    "input LSB."),
}
#: Keys of a [learning] or [modules.NAME] table: name -> (section of the module config it
#: sets, attribute).
LEARNING_KEYS = {k: v[:2] for k, v in _LEARNING.items()}
#: Extra keys of a [modules.NAME] table.
MODULE_ONLY_KEYS = ("ranges", "lfsr_seed")

_DEFAULT_LEARNING = {
    "beta": 0.1, "lambda": 0.8, "discount": 0.5, "actor_rate": 10.0, "delta": 0.5,
    "noise": 1.0, "tie_noise": 1e-6, "actor_limit": 1000.0,
    "t_ini": 0.15, "t_min": 0.05, "pr_min": 0.9, "arm_alpha": 0.5,
    "arm_gamma": 1 / 128, "arm_eta": 1 / 128, "prune_at": 0,
    "neurons": 128, "width": 8, "lanes": 1, "centre_frac": 8,
}


@dataclass(frozen=True)
class ModuleConfig:
    """Everything one template needs: decoder shape and registers, learner, ranges."""

    name: str
    shape: DecoderParams
    arm: LearningParams
    learner: Learner
    ranges: tuple


@dataclass(frozen=True)
class AgentConfig:
    """The whole configuration: seed, senses, [learning] defaults, per-module overrides.

    Use :meth:`module` to resolve one module's :class:`ModuleConfig`.
    """

    seed: int = 0
    senses: Senses = field(default_factory=Senses)
    learning: dict = field(default_factory=lambda: dict(_DEFAULT_LEARNING))
    modules: dict = field(default_factory=dict)
    source: str = field(default="<defaults>", compare=False)

    # ------------------------------------------------------------------ resolve
    def module_keys(self, name, declared=None):
        """The learning keys in force for module ``name``: [learning], then the
        declaration's own keys (``declared``), then [modules.NAME]."""
        keys = dict(self.learning)
        keys.update({k: v for k, v in (declared or {}).items() if k in LEARNING_KEYS})
        over = self.modules.get(name, {})
        keys.update({k: v for k, v in over.items() if k in LEARNING_KEYS})
        return keys

    def module_configs(self, decls, agent_name=None):
        """The :class:`ModuleConfig` of each declared module, in order, once every
        ``[modules.NAME]`` is known to name one of them (``agent_name`` for the message;
        default "this agent")."""
        names = [d.name for d in decls]
        for name in self.modules:
            if name not in names:
                who = "this agent" if agent_name is None else f"the agent {agent_name}"
                raise MbaError(f"{self.source}: [modules.{show_key(name)}] is not a module of "
                               f"{who}; modules: {', '.join(names)}")
        return [self.module_of(d, k) for k, d in enumerate(decls)]

    def module_of(self, decl, index=0):
        """The :class:`ModuleConfig` of a declared module (see :meth:`module`)."""
        return self.module(decl.name, decl.dims, decl.ranges, index, dict(decl.learning))

    def module(self, name, dims, default_ranges, index=0, declared=None):
        """The :class:`ModuleConfig` of module ``name`` with ``dims`` decoder inputs.

        ``index`` (the module's position in the agent) derives its LFSR seed from
        ``seed`` unless ``lfsr_seed`` is set. ``declared``: the module declaration's
        own keys, between [learning] and [modules.NAME].
        """
        place = f"{self.source}: [modules.{show_key(name)}]"
        keys = self.module_keys(name, declared)
        over = {**(declared or {}), **self.modules.get(name, {})}
        ranges = over.get("ranges", default_ranges)
        ranges = _check_ranges(place, ranges, dims)
        lfsr = over.get("lfsr_seed")
        if lfsr is None:
            lfsr = lfsr_seed(self.seed, index)
        try:
            shape = DecoderParams(neurons=keys["neurons"], dims=dims, width=keys["width"],
                                  lanes=keys["lanes"], centre_frac=keys["centre_frac"])
            arm = LearningParams(t_ini=keys["t_ini"], t_min=keys["t_min"],
                                 pr_min=keys["pr_min"], alpha=keys["arm_alpha"],
                                 gamma=keys["arm_gamma"], eta=keys["arm_eta"],
                                 prune_at=keys["prune_at"], seed=lfsr)
        except MbaError as exc:
            raise MbaError(f"{place}: {exc}") from None
        if arm.t_min > dims or arm.t_ini > dims:
            raise MbaError(f"{place}: t_ini and t_min must be below dims = {dims} "
                           f"(normalised L1 units), not {arm.t_ini}, {arm.t_min}")
        learner = Learner(beta=keys["beta"], lam=keys["lambda"], discount=keys["discount"],
                          actor_rate=keys["actor_rate"], delta=keys["delta"],
                          noise=keys["noise"], tie_noise=keys["tie_noise"],
                          actor_limit=keys["actor_limit"])
        return ModuleConfig(name, shape, arm, learner, ranges)

    def with_module(self, name, **keys):
        """A copy with keys of module ``name`` overridden (validated)."""
        mods = {k: dict(v) for k, v in self.modules.items()}
        mods.setdefault(name, {}).update(keys)
        return config_from_dict(self._dict(modules=mods), self.source)

    def with_learning(self, **keys):
        """A copy with [learning] keys overridden (validated)."""
        learning = dict(self.learning)
        learning.update(keys)
        return config_from_dict(self._dict(learning=learning), self.source)

    def with_senses(self, **keys):
        """A copy with [senses] keys overridden (validated)."""
        f = validate(ConfigFile, {"senses": keys}, self.source, MbaError)
        return replace(self, senses=self.senses.model_copy(update=set_keys(f.senses)))

    def with_seed(self, seed):
        """A copy with another seed (validated)."""
        validate(ConfigFile, {"seed": seed}, self.source, MbaError)
        return replace(self, seed=seed)

    # ------------------------------------------------------------------ output
    def _dict(self, learning=None, modules=None):
        d = {"seed": self.seed,
             "senses": {name: getattr(self.senses, name) for name in Senses.model_fields},
             "learning": dict(self.learning if learning is None else learning),
             "modules": {k: dict(v) for k, v in
                         (self.modules if modules is None else modules).items()}}
        for mod in d["modules"].values():
            if "ranges" in mod:
                mod["ranges"] = [list(r) for r in mod["ranges"]]
        return d

    def to_dict(self):
        """A plain dict (TOML and JSON serialisable) that :func:`config_from_dict` reads back."""
        return self._dict()

    def to_toml(self):
        import tomli_w

        return tomli_w.dumps(self.to_dict())


def lfsr_seed(seed, index):
    """A decoder's LFSR seed (1..65535) from the agent seed and the module index."""
    x = (seed * 0x9E3779B1 + (index + 1) * 0x85EBCA77) & 0xFFFFFFFF
    x ^= x >> 16
    x = (x * 0x7FEB352D) & 0xFFFFFFFF
    x ^= x >> 15
    return (x % 0xFFFF) + 1


def default_config():
    """The built-in defaults (the same as ``configs/default.toml``)."""
    return AgentConfig()


# ---------------------------------------------------------------------- the file
def _no_default(schema):
    schema.pop("default", None)         # a module's key falls back to [learning]'s


def _learning_fields(defaults):
    """The fields of a learning table: with the built-in defaults, or none (a module's
    table, where a missing key is [learning]'s)."""
    out = {}
    for key, (_, attr, ann, doc) in _LEARNING.items():
        default = {"default": _DEFAULT_LEARNING[key]} if defaults else \
            {"default": None, "json_schema_extra": _no_default}
        out[attr if key == "lambda" else key] = (ann, Field(alias=key, description=doc,
                                                            **default))
    return out


Int16 = Annotated[int, Field(json_schema_extra={"minimum": -32768, "maximum": 32767})]


def _check_pairs(ranges):
    for j, (lo, hi) in enumerate(ranges):
        if lo >= hi:
            raise mistake("is empty", "low < high", key=(j,), value=[lo, hi])
        if not -32768 <= lo < hi <= 32767:
            raise mistake("is out of range", "-32768 <= low < high <= 32767 (16-bit inputs)",
                          key=(j,), value=[lo, hi])
    return ranges


#: Raw ranges of a module's decoder inputs (the normaliser's), one [low, high] a input.
Ranges = Annotated[list[Annotated[list[Int16], Field(min_length=2, max_length=2)]],
                   AfterValidator(_check_pairs),
                   Allowed("a list of [low, high] integer pairs, one per decoder input")]
_LFSR = (Annotated[int, Field(ge=1, le=0xFFFF), Allowed("an integer 1..65535")],
         Field(None, description="The decoder's LFSR seed, 1..65535 (default: derived from "
               "the agent's seed and the module's index).", json_schema_extra=_no_default))
_RANGES = (Ranges, Field(None, description="The raw range [low, high] of each decoder input (the "
                 "normaliser), one pair per input.", json_schema_extra=_no_default))

LearningTable = create_model(
    "LearningTable", __base__=Table, __doc__="[learning]: every module's learning "
    "constants and decoder shape, unless its own table overrides a key.",
    **_learning_fields(True))
ModuleLearning = create_model(
    "ModuleLearning", __base__=Table, __doc__="A module declaration's own configuration "
    "defaults: any [learning] key, and lfsr_seed.", **_learning_fields(False), lfsr_seed=_LFSR)
ModuleTable = create_model(
    "ModuleTable", __base__=Table, __doc__="[modules.NAME]: one module's keys: any "
    "[learning] key, ranges and lfsr_seed.", **_learning_fields(False), ranges=_RANGES,
    lfsr_seed=_LFSR)


class ConfigFile(Table):
    """An agent configuration file (configs/default.toml is the built-in defaults)."""

    seed: Annotated[int, Field(ge=0, lt=2 ** 63), Allowed("an integer 0 <= seed < 2**63")] = 0
    """Exploration noise; the decoders' LFSR seeds derive from it."""
    senses: Senses = Senses()
    """The modules' input and reward functions."""
    learning: LearningTable = LearningTable()
    """Every module, unless its own table overrides a key."""
    modules: dict[str, ModuleTable] = {}
    """Per module (by its declared name): any [learning] key, ranges and lfsr_seed."""


def set_keys(table):
    """The keys a validated table sets, as the file names them (ranges as tuples)."""
    out = table.model_dump(by_alias=True, exclude_unset=True)
    if "ranges" in out:
        out["ranges"] = tuple((lo, hi) for lo, hi in out["ranges"])
    return out


def load_config(path):
    """Read and validate a TOML configuration file.

    Raises
    ------
    MbaError
        Missing or unreadable file, a TOML syntax error, an unknown key, a wrong type
        or a value out of range: one line naming the file and the key.
    """
    return parse_config(read_text(path, "configuration", MbaError), str(path))


def parse_config(text, source="<string>"):
    """Parse configuration TOML text (see :func:`load_config`)."""
    return config_from_dict(parse_toml(text, source, "configuration", MbaError), source)


def config_from_dict(data, source="<dict>"):
    """Validate a configuration given as a dict (as TOML gives it)."""
    f = validate(ConfigFile, data, source, MbaError)
    learning = dict(_DEFAULT_LEARNING)
    learning.update(set_keys(f.learning))
    modules = {name: set_keys(table) for name, table in f.modules.items()}
    check_arm(source, "[learning]", learning)
    for name, keys in modules.items():
        check_arm(source, where(ConfigFile, data, ("modules", name)), keys)
    cfg = AgentConfig(seed=f.seed, senses=f.senses, learning=learning,
                      modules=modules, source=source)
    # resolve every module's shape once so that range errors appear now, not at run time
    for name in modules:
        _check_shape(source, where(ConfigFile, data, ("modules", name)), cfg.module_keys(name))
    _check_shape(source, "[learning]", learning)
    return cfg


def _check_shape(source, place, keys):
    try:
        DecoderParams(neurons=keys["neurons"], dims=1, width=keys["width"],
                      lanes=keys["lanes"], centre_frac=keys["centre_frac"])
    except MbaError as exc:
        raise MbaError(f"{source}: {place}: {exc}") from None


def check_arm(source, place, keys):
    """The ARM constants a table sets, through :class:`LearningParams`' own checks
    (rates in (0, 1], ...); ``place`` names the table in the message."""
    arm = {LEARNING_KEYS[k][1]: v for k, v in keys.items()
           if LEARNING_KEYS.get(k, ("",))[0] == "arm"}
    try:
        LearningParams(**arm)
    except MbaError as exc:
        bad = next((k for k in keys if LEARNING_KEYS.get(k, ("",))[0] == "arm"
                    and LEARNING_KEYS[k][1] in str(exc).split()[0]), None)
        raise MbaError(f"{source}: {place} {bad + ': ' if bad else ''}{exc}") from None


def _check_ranges(place, ranges, dims):
    """A module's ranges, one per decoder input (the file's form is checked already; a
    declaration's defaults come from code)."""
    ranges = tuple((int(lo), int(hi)) for lo, hi in ranges)
    if len(ranges) != dims:
        raise MbaError(f"{place}: ranges has {len(ranges)} pairs; allowed: {dims}, one per "
                       "decoder input")
    for lo, hi in ranges:
        if not -32768 <= lo < hi <= 32767:
            raise MbaError(f"{place}: range [{show(lo)}, {show(hi)}] is not allowed; allowed: "
                           "-32768 <= low < high <= 32767")
    return ranges
