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

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from hdl.contract.params import DecoderParams, LearningParams
from hdl.contract.errors import MbaError

__all__ = ["Senses", "Learner", "ModuleConfig", "AgentConfig", "load_config",
           "parse_config", "config_from_dict", "LEARNING_KEYS", "default_config",
           "learning_table", "read_toml_text", "parse_toml"]


@dataclass(frozen=True)
class Senses:
    """Constants of the modules' input and reward functions (docs/paper.md, sections 7-8).

    Attributes
    ----------
    rho1 : float
        Cruise's dangerous distance of eq. (17), cm (Sec. V-A and VI-B: 100).
    rho2 : float
        Safety ensurance's dangerous distance of eq. (20), cm.
    clear_c, clear_bd : float
        "No obstacle in front" (Table I): URF C above ``clear_c`` and B, D above
        ``clear_bd`` cm (the robot's values, Sec. VI-B; docs/paper.md R27).
    vacancy_a, vacancy_b : float
        The weights a, b of LeftVacancy / RightVacancy (Sec. IV-C).
    theta_tolerance : float
        The primitives' reward is 0 when |theta| is below this, degrees (Sec. IV-A).
    eps_tolerance : float
        The compositions' reward is 0 when eps is below this (Sec. V-A).
    alpha_clip : float
        Goal seeking's input alpha is clipped to +- this many degrees.
    u_zero : float
        u(0), the unit step at 0 in the reward rules (docs/firmware.md, learning pitfall 5).
    bump_penalty : float
        The reward of a bump: every module in its trial learns the transition into a
        bump with ``r = -bump_penalty`` in place of its own rule's reward (0: the
        paper's rules alone, the bump teaches nothing of itself; docs/firmware.md).
    """

    rho1: float = 100.0
    rho2: float = 150.0
    clear_c: float = 300.0
    clear_bd: float = 250.0
    vacancy_a: float = 0.7
    vacancy_b: float = 0.5
    theta_tolerance: float = 2.0
    eps_tolerance: float = 0.2
    alpha_clip: float = 90.0
    u_zero: float = 1.0
    bump_penalty: float = 0.0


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


#: Keys of a [learning] or [modules.NAME] table: name -> (section of the module
#: config it sets, attribute, kind).
LEARNING_KEYS = {
    # critic and actor
    "beta": ("learner", "beta", "rate01"),
    "lambda": ("learner", "lam", "unit"),
    "discount": ("learner", "discount", "unit"),
    "actor_rate": ("learner", "actor_rate", "positive"),
    "delta": ("learner", "delta", "unit"),
    "noise": ("learner", "noise", "nonneg"),
    "tie_noise": ("learner", "tie_noise", "nonneg"),
    "actor_limit": ("learner", "actor_limit", "nonneg"),
    # ARM decoder registers
    "t_ini": ("arm", "t_ini", "float"),
    "t_min": ("arm", "t_min", "float"),
    "pr_min": ("arm", "pr_min", "float"),
    "arm_alpha": ("arm", "alpha", "float"),
    "arm_gamma": ("arm", "gamma", "float"),
    "arm_eta": ("arm", "eta", "float"),
    "prune_at": ("arm", "prune_at", "int"),
    # decoder shape
    "neurons": ("shape", "neurons", "int"),
    "width": ("shape", "width", "int"),
    "lanes": ("shape", "lanes", "int"),
    "centre_frac": ("shape", "centre_frac", "int"),
}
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
                raise MbaError(f"{self.source}: [modules.{_key(name)}] is not a module of "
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
        where = f"{self.source}: [modules.{_key(name)}]"
        keys = self.module_keys(name, declared)
        over = {**(declared or {}), **self.modules.get(name, {})}
        ranges = over.get("ranges", default_ranges)
        ranges = _check_ranges(where, ranges, dims)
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
            raise MbaError(f"{where}: {exc}") from None
        if arm.t_min > dims or arm.t_ini > dims:
            raise MbaError(f"{where}: t_ini and t_min must be below dims = {dims} "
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
        return replace(self, senses=replace(self.senses, **_senses(self.source, keys)))

    def with_seed(self, seed):
        _check_seed(self.source, seed)
        return replace(self, seed=seed)

    # ------------------------------------------------------------------ output
    def _dict(self, learning=None, modules=None):
        return {"seed": self.seed,
                "senses": {f.name: getattr(self.senses, f.name) for f in fields(Senses)},
                "learning": dict(self.learning if learning is None else learning),
                "modules": {k: dict(v) for k, v in
                            (self.modules if modules is None else modules).items()}}

    def to_dict(self):
        """A plain dict (TOML and JSON serialisable) that :func:`config_from_dict` reads back."""
        d = self._dict()
        for mod in d["modules"].values():
            if "ranges" in mod:
                mod["ranges"] = [list(r) for r in mod["ranges"]]
        return d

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


# ---------------------------------------------------------------------- parsing
def load_config(path):
    """Read and validate a TOML configuration file.

    Raises
    ------
    MbaError
        Missing or unreadable file, a TOML syntax error, an unknown key, a wrong type
        or a value out of range: one line naming the file and the key.
    """
    return parse_config(read_toml_text(path, "configuration"), str(path))


def parse_config(text, source="<string>"):
    """Parse configuration TOML text (see :func:`load_config`)."""
    return config_from_dict(parse_toml(text, source, "a configuration file"), source)


def read_toml_text(path, what):
    """The text of a TOML file a user gives (``what`` it is, for messages: "configuration",
    "agent declaration"); UTF-8, a byte order mark allowed. One line on any failure."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MbaError(f"{path}: no such {what} file") from None
    except (OSError, ValueError) as exc:
        raise MbaError(f"{path}: cannot read the {what}: "
                       f"{getattr(exc, 'strerror', None) or exc}") from None
    try:
        return raw.decode("utf-8-sig")     # a byte order mark is allowed
    except UnicodeDecodeError as exc:
        raise MbaError(f"{path}: not UTF-8 text (byte {exc.start}); allowed: a TOML "
                       f"{what} file") from None


def parse_toml(text, source, allowed):
    """``tomllib.loads`` with its failures as one line naming ``source``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MbaError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise MbaError(f"{source}: not valid TOML here: arrays or tables nested too deeply; "
                       f"allowed: {allowed} (tables of keys)") from None
    except ValueError as exc:      # an integer of more than 4300 digits
        raise MbaError(f"{source}: not valid TOML here: {exc}".split(";")[0]) from None


_TOP = ("seed", "senses", "learning", "modules")


def config_from_dict(data, source="<dict>"):
    """Validate a configuration given as a dict (as TOML gives it)."""
    if not isinstance(data, dict):
        raise MbaError(f"{source}: a configuration is a table of keys, not {type(data).__name__}")
    for key in data:
        if key not in _TOP:
            raise MbaError(f"{source}: unknown key '{_key(key)}'; allowed: {', '.join(_TOP)}")
    seed = data.get("seed", 0)
    _check_seed(source, seed)
    senses = Senses(**_senses(source, data.get("senses", {})))
    learning = dict(_DEFAULT_LEARNING)
    learning.update(learning_table(source, "[learning]", data.get("learning", {}), False))
    mods = data.get("modules", {})
    if not isinstance(mods, dict):
        raise MbaError(f"{source}: [modules] must be a table of [modules.NAME] tables")
    modules = {}
    for name, table in mods.items():
        modules[name] = learning_table(source, f"[modules.{_key(name)}]", table, True)
    cfg = AgentConfig(seed=seed, senses=senses, learning=learning, modules=modules,
                      source=source)
    # resolve every module once so that range errors appear now, not at run time
    for name, over in modules.items():
        try:
            keys = cfg.module_keys(name)
            DecoderParams(neurons=keys["neurons"], dims=1, width=keys["width"],
                          lanes=keys["lanes"], centre_frac=keys["centre_frac"])
        except MbaError as exc:
            raise MbaError(f"{source}: [modules.{_key(name)}]: {exc}") from None
    try:
        keys = dict(learning)
        DecoderParams(neurons=keys["neurons"], dims=1, width=keys["width"],
                      lanes=keys["lanes"], centre_frac=keys["centre_frac"])
    except MbaError as exc:
        raise MbaError(f"{source}: [learning]: {exc}") from None
    return cfg


def show_value(value, limit=60, quote=True):
    """A value for a message (config and checkpoint errors): one line, at most ``limit``
    characters; ``quote=False`` shows a string without quotes, escaped."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"<an integer of {len(str(value))} digits>" if value.bit_length() < 14000 \
            else "<a huge integer>"
    text = repr(value) if quote else str(value).encode("unicode_escape").decode("ascii")
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _key(key):
    """A key or module name for a message: as is if it is plain, else escaped, and
    shortened."""
    text = str(key)
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= 60 else text[:57] + "..."


def _finite(value):
    """A number (not a bool) that is finite as a float (an integer too large for a
    float is not)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _check_seed(source, seed):
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        raise MbaError(f"{source}: seed = {show_value(seed)} is not allowed; allowed: an integer "
                       "0 <= seed < 2**63")


def _senses(source, table):
    if not isinstance(table, dict):
        raise MbaError(f"{source}: [senses] must be a table")
    names = [f.name for f in fields(Senses)]
    out = {}
    for key, value in table.items():
        if key not in names:
            raise MbaError(f"{source}: [senses] unknown key '{_key(key)}'; allowed: "
                           f"{', '.join(names)}")
        if not _finite(value):
            raise MbaError(f"{source}: [senses] {key} = {show_value(value)} is not allowed; allowed: "
                           "a number")
        if key == "u_zero" and value not in (0, 1):
            raise MbaError(f"{source}: [senses] u_zero = {show_value(value)} is not allowed; allowed: "
                           "0 or 1")
        if key in ("vacancy_a", "vacancy_b") and not 0 <= value <= 1:
            raise MbaError(f"{source}: [senses] {key} = {show_value(value)} is out of range; allowed: "
                           "0 to 1")
        if key not in ("u_zero", "vacancy_a", "vacancy_b") and value < 0:
            raise MbaError(f"{source}: [senses] {key} = {show_value(value)} is out of range; "
                           "allowed: >= 0")
        out[key] = float(value)
    return out


_KIND_TEXT = {
    "rate01": "a number in (0, 1]",
    "unit": "a number in [0, 1]",
    "positive": "a number > 0",
    "nonneg": "a number >= 0",
    "float": "a number",
    "int": "an integer",
}


def learning_table(source, where, table, module, extra=None):
    """Validate one [learning] (``module`` False) or [modules.NAME] table; return it.
    ``extra``: the module-only keys allowed (default all of :data:`MODULE_ONLY_KEYS`)."""
    if not isinstance(table, dict):
        raise MbaError(f"{source}: {where} must be a table")
    allowed = list(LEARNING_KEYS) + (list(MODULE_ONLY_KEYS if extra is None else extra)
                                     if module else [])
    out = {}
    for key, value in table.items():
        if key not in allowed:
            raise MbaError(f"{source}: {where} unknown key '{_key(key)}'; allowed: "
                           f"{', '.join(allowed)}")
        if key == "ranges":
            out[key] = value  # checked against the module's dims when resolved
            if not isinstance(value, (list, tuple)) or not all(
                    isinstance(r, (list, tuple)) and len(r) == 2 and
                    all(isinstance(x, int) and not isinstance(x, bool) for x in r)
                    for r in value):
                raise MbaError(f"{source}: {where} ranges = {show_value(value)} is not allowed; "
                               "allowed: a list of [low, high] integer pairs, one per decoder "
                               "input")
            out[key] = tuple((int(lo), int(hi)) for lo, hi in value)
            continue
        if key == "lfsr_seed":
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 0xFFFF:
                raise MbaError(f"{source}: {where} lfsr_seed = {show_value(value)} is not allowed; "
                               "allowed: an integer 1..65535")
            out[key] = value
            continue
        kind = LEARNING_KEYS[key][2]
        ok = not isinstance(value, bool)
        if kind == "int":
            ok = ok and isinstance(value, int)
            if ok and not -2 ** 63 <= value < 2 ** 63:
                raise MbaError(f"{source}: {where} {key} = {show_value(value)} is out of range; "
                               "allowed: an integer in the key's range (see configs/default.toml)")
        else:
            ok = _finite(value)
            if ok:
                value = float(value)
                ok = {"rate01": 0 < value <= 1, "unit": 0 <= value <= 1,
                      "positive": value > 0, "nonneg": value >= 0}.get(kind, True)
        if not ok:
            raise MbaError(f"{source}: {where} {key} = {show_value(value)} is not allowed; allowed: "
                           f"{_KIND_TEXT[kind]}")
        out[key] = value
    # the ARM constants through LearningParams' own checks (rates in (0, 1], ...)
    arm = {LEARNING_KEYS[k][1]: v for k, v in out.items() if LEARNING_KEYS.get(k, ("",))[0] == "arm"}
    try:
        LearningParams(**arm)
    except MbaError as exc:
        bad = next((k for k in out if LEARNING_KEYS.get(k, ("",))[0] == "arm"
                    and LEARNING_KEYS[k][1] in str(exc).split()[0]), None)
        raise MbaError(f"{source}: {where} {bad + ': ' if bad else ''}{exc}") from None
    return out


def _check_ranges(where, ranges, dims):
    try:
        ranges = tuple((int(lo), int(hi)) for lo, hi in ranges)
    except (TypeError, ValueError):
        raise MbaError(f"{where}: ranges = {show_value(ranges)} is not allowed; allowed: [low, high] "
                       "integer pairs") from None
    if len(ranges) != dims:
        raise MbaError(f"{where}: ranges has {len(ranges)} pairs; allowed: {dims}, one per "
                       "decoder input")
    for lo, hi in ranges:
        if not -32768 <= lo < hi <= 32767:
            raise MbaError(f"{where}: range [{show_value(lo)}, {show_value(hi)}] is not allowed; allowed: "
                           "-32768 <= low < high <= 32767")
    return ranges
