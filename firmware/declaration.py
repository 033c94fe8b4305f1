"""Agent declaration files: a whole MBA as data, TOML (``docs/agents.md``).

The paper's MBA is one such file, ``firmware/agents/mba.toml`` (built in as ``mba``),
and the agent's five modules are loaded from it. Layout::

    [agent]
    name = "mba"                      # optional, for messages and reports
    root = "safety_ensurance"         # optional: default the last module no
                                      # composition uses

    [[module]]                        # one table per module, in decoder order
    name = "vacancy_pursuing"
    kind = "primitive"                # or "composition"
    inputs = ["expected", "phi"]      # S: one expression per decoder input
    ranges = [[-40, 40], [-40, 40]]   # raw range of each input (the normaliser)
    expected = { select = "longest", angles = [-40, -20, 0, 20, 40], clear = 0 }
    reward = { rule = "change", quantity = "expected - phi" }
    # oracle = "..."                  # optional; default from the reward rule
    # children = ["a", "b"]           # a composition: its two children, and
    # mixer = "pair"                  #   the mixer of eqs. (16), (19)
    # learning = { neurons = 64 }     # the module's own configuration defaults
    # doc = "..."

Expressions, rule tables and reward rules: :mod:`firmware.vocabulary`. Every mistake
(an unknown key or input, a child that does not exist, a cycle of compositions, an
empty range, ...) raises :class:`~hdl.contract.errors.MbaError` with one line naming
the file, the module and the field.

A :class:`Declaration` knows its canonical form (:meth:`Declaration.to_dict`, what a
checkpoint records) and its digest (of everything that computes: not the names of
the agent, not the docs); it pickles as that form, so it travels to Dask workers and
cocotb jobs.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Annotated, Literal

from pydantic import AfterValidator, Discriminator, Field, Tag

from hdl.contract.errors import MbaError
from hdl.contract.params import normaliser_scale
from hdl.contract.validation import (Allowed, Table, fail, parse_toml, read_text, show,
                                     validate, where)
from .config import AgentConfig, ModuleLearning, Ranges, check_arm, set_keys
from .template import Composition, Primitive
from .vocabulary import (NAMES, REWARD_RULES, SENSES_NAMES, Expression, RuleTable,
                         change_reward, expected_output_reward, steer_oracle)

__all__ = ["Declaration", "load_declaration", "parse_declaration", "declaration_from_dict",
           "paper_declaration", "declared_modules", "BUILTIN_AGENTS", "check_declarations",
           "MIXERS", "AgentFile"]

#: Built-in declarations: name -> file.
BUILTIN_DIR = Path(__file__).resolve().parent / "agents"
BUILTIN_AGENTS = {"mba": BUILTIN_DIR / "mba.toml"}
#: The mixers a composition may name (eqs. 16 and 19: two children).
MIXERS = {"pair": 2}
#: Most modules of an agent: the coprocessor's decoder windows below its global one
#: (``hdl.rtl.coprocessor.MAX_DECODERS``; a test holds the two equal).
MAX_MODULES = 15

Expr = Annotated[str | int | float, Allowed("an expression (a string) or a number")]


class ExpectedRule(Table):
    """Table I as data: the expected value for the longest or shortest front URF."""

    select: Literal["longest", "shortest"]
    """The front URF that picks the row: the longest or the shortest of A..E."""
    angles: Annotated[list[Expr], Field(min_length=5, max_length=5),
                      Allowed("five entries, for A..E, each a number or an expression")]
    """The entry of each row, for A..E: a number or an expression, degrees."""
    clear: Expr | None = Field(None, json_schema_extra=lambda s: s.pop("default"))
    """The value when there is no obstacle in front (optional)."""


def _expected_kind(value):
    return "table" if isinstance(value, dict) else "expression"


class ChangeReward(Table):
    """Eqs. (12) and (15): r = -u(|q(t)| - |q(t-1)|) once |q(t)| reaches the tolerance."""

    rule: Literal["change"]
    """The reward rule: the change of |quantity|."""
    quantity: Expr
    """The expression whose |change| the rule judges (eqs. 12, 15)."""
    tolerance: Expr = Field(None, json_schema_extra=lambda s: s.pop("default"))
    """r = 0 while |quantity| is below this (default theta_tolerance)."""


class ExpectedOutputReward(Table):
    """Eqs. (17)-(20): on eps = |E[Y] - y|, r = -u(eps(t) - eps(t-1))."""

    rule: Literal["expected_output"]
    """The reward rule: how far the output is from the module's expected value."""
    tolerance: Expr = Field(None, json_schema_extra=lambda s: s.pop("default"))
    """r = 0 while eps is below this (default eps_tolerance)."""


def _printable(name):
    if not name.isprintable():
        raise ValueError("not printable")
    return name


class _Module(Table):
    name: Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$"),
                    Allowed("an identifier (letters, digits, _)")]
    """The module's name: an identifier, unique in the agent."""
    kind: str
    """primitive or composition."""
    doc: str = ""
    """What the module does (not part of the digest)."""
    inputs: Annotated[list[Expr], Field(min_length=1, max_length=8),
                      Allowed("a list of 1 to 8 expressions, one per decoder input")]
    """S: one expression per decoder input (firmware/vocabulary.py)."""
    ranges: Ranges
    """The raw range [low, high] of each input (the normaliser), one pair per input."""
    expected: Annotated[Annotated[Expr, Tag("expression")] | Annotated[ExpectedRule, Tag("table")],
                        Discriminator(_expected_kind)] = \
        Field(None, json_schema_extra=lambda s: s.pop("default"))
    """The module's expected value: an expression or a rule table (Table I)."""
    reward: Annotated[ChangeReward | ExpectedOutputReward, Field(discriminator="rule")]
    """The reward rule: change (eqs. 12, 15) or expected_output (eqs. 17-20)."""
    oracle: Expr = Field(None, json_schema_extra=lambda s: s.pop("default"))
    """The teacher's action for this module (default from the reward rule)."""
    learning: ModuleLearning = ModuleLearning()
    """The module's own configuration defaults: any [learning] key, and lfsr_seed."""

    @classmethod
    def label(cls, key, index, item):
        name = item.get("name") if isinstance(item, dict) else None
        ok = isinstance(name, str) and name.isidentifier() and len(name) <= 60
        return f"module {name}" if ok else f"module {index + 1}"


class PrimitiveDecl(_Module):
    """A primitive module: it learns its own action."""

    kind: Literal["primitive"]
    """primitive or composition."""


class CompositionDecl(_Module):
    """A composition: it mixes its two children's actions (eqs. 16, 19)."""

    kind: Literal["composition"]
    """primitive or composition."""
    children: Annotated[list[str], Field(min_length=MIXERS["pair"], max_length=MIXERS["pair"]),
                        Allowed(f"a list of {MIXERS['pair']} module names (mixer pair)")]
    """The two modules it mixes."""
    mixer: Literal[tuple(MIXERS)] = "pair"
    """The mixer of eqs. (16), (19)."""


class AgentTable(Table):
    """[agent]: the agent's name, root and doc."""

    name: Annotated[str, Field(min_length=1), AfterValidator(_printable),
                    Allowed("a non-empty string")] = \
        Field(None, json_schema_extra=lambda s: s.pop("default"))
    """For messages and reports (default: the file's name)."""
    root: str = Field(None, json_schema_extra=lambda s: s.pop("default"))
    """The module that drives the car (default: the last module no composition uses)."""
    doc: str = ""
    """What the agent is."""


class AgentFile(Table):
    """An agent declaration file: a whole MBA as data (docs/agents.md)."""

    agent: AgentTable = AgentTable()
    """The agent's name, root and doc."""
    module: Annotated[list[Annotated[PrimitiveDecl | CompositionDecl,
                                     Field(discriminator="kind")]],
                      Field(min_length=1, max_length=MAX_MODULES),
                      Allowed(f"1 to {MAX_MODULES} [[module]] tables, one per module (one "
                              "decoder each on the coprocessor)")]
    """One table per module, in decoder order."""


#: The fields of a module table, in the canonical order.
_MODULE_KEYS = ("name", "kind", "doc", "inputs", "ranges", "expected", "reward", "oracle",
                "children", "mixer", "learning")


def check_declarations(decls):
    """Validate a list of module declarations; return them by name.

    Names unique, children declared, every module the child of at most one
    composition, no cycles.
    """
    by_name = {}
    for d in decls:
        d.check()
        if d.name in by_name:
            raise MbaError(f"module {d.name} is declared twice")
        by_name[d.name] = d
    parent = {}
    for d in decls:
        for c in d.children:
            if c not in by_name:
                raise MbaError(f"composition {d.name}: child {c!r} is not declared; declared: "
                               f"{', '.join(by_name)}")
            if c in parent:
                raise MbaError(f"module {c} is a child of both {parent[c]} and {d.name}")
            parent[c] = d.name
    order = [d.name for d in decls]
    for d in decls:
        seen, n = set(), d.name
        while n in parent:
            if n in seen:
                path = _cycle(parent, n, order)
                raise MbaError(f"module {path[0]}: children: compositions form a cycle "
                               f"({' -> '.join(path)}, each a child of the next)")
            seen.add(n)
            n = parent[n]
    return by_name


def _cycle(parent, on_cycle, order):
    """The cycle through ``on_cycle``, from its first declared module, closed."""
    ring, n = [on_cycle], parent[on_cycle]
    while n != on_cycle:
        ring.append(n)
        n = parent[n]
    k = ring.index(min(ring, key=order.index))
    ring = ring[k:] + ring[:k]
    return ring + [ring[0]]


class Declaration:
    """A validated agent declaration: its modules (:class:`~firmware.template.Primitive`
    and :class:`~firmware.template.Composition`), its root, its canonical form.

    Build one with :func:`load_declaration`, :func:`parse_declaration` or
    :func:`declaration_from_dict`.
    """

    def __init__(self, data, modules, source):
        self.data = data
        self.modules = tuple(modules)
        self.source = source
        self.by_name = {m.name: m for m in self.modules}
        self.name = data["agent"]["name"]
        self.root = data["agent"]["root"]
        core = {"root": self.root,
                "module": [{k: v for k, v in m.items() if k != "doc"}
                           for m in self.data["module"]]}
        #: SHA-256 (hex) of what computes: modules, rules, ranges, shapes, root (not
        #: the agent's name, not the docs).
        self.digest = hashlib.sha256(json.dumps(core, sort_keys=True).encode()).hexdigest()

    def to_dict(self):
        """The canonical form (defaults filled in, expressions normalised)."""
        return json.loads(json.dumps(self.data))

    def __reduce__(self):
        return (declaration_from_dict, (self.data, self.source))

    def __eq__(self, other):
        return isinstance(other, Declaration) and other.digest == self.digest

    def __hash__(self):
        return hash(self.digest)

    def __repr__(self):
        return f"<Declaration {self.name} ({len(self.modules)} modules) from {self.source}>"

    def difference(self, other):
        """The first place where ``other`` differs, as text (for messages)."""
        a, b = self.data["module"], other.data["module"]
        names_a, names_b = [m["name"] for m in a], [m["name"] for m in b]
        if names_a != names_b:
            return f"the modules are {', '.join(names_a)} here, {', '.join(names_b)} there"
        for ma, mb in zip(a, b):
            for key in _MODULE_KEYS:
                if key != "doc" and ma.get(key) != mb.get(key):
                    return f"module {ma['name']} differs in its {key}"
        if self.root != other.root:
            return f"the root is {self.root} here, {other.root} there"
        return "they are equal"


def declared_modules(agent):
    """The module declarations of a :class:`Declaration`, of a sequence of Python
    declarations, or of None (the paper's), as a tuple."""
    agent = paper_declaration() if agent is None else agent
    return agent.modules if isinstance(agent, Declaration) else tuple(agent)


def paper_declaration():
    """The paper's MBA (Fig. 1), from ``firmware/agents/mba.toml``."""
    global _PAPER
    if _PAPER is None:
        _PAPER = load_declaration("mba")
    return _PAPER


_PAPER = None


def load_declaration(spec):
    """A built-in declaration by name (``mba``) or a declaration file (``*.toml``)."""
    if isinstance(spec, Declaration):
        return spec
    text = str(spec)
    if text in BUILTIN_AGENTS:
        path = BUILTIN_AGENTS[text]
    else:
        path = Path(text)
        if path.suffix != ".toml" and not path.exists():
            raise MbaError(f"agent {show(text)} is not allowed; allowed: a built-in "
                           f"declaration ({', '.join(BUILTIN_AGENTS)}) or a declaration "
                           "file (.toml)")
    return parse_declaration(read_text(path, "agent declaration", MbaError), str(path))


def parse_declaration(text, source="<string>"):
    """Parse declaration TOML text (see the module docstring)."""
    return declaration_from_dict(parse_toml(text, source, "agent declaration", MbaError), source)


def declaration_from_dict(data, source="<dict>"):
    """Validate a declaration given as a dict (as TOML gives it, or :meth:`to_dict`)."""
    f = validate(AgentFile, data, source, MbaError)
    mods, canon = [], []
    for k, m in enumerate(f.module):
        decl, entry = _module(source, data, k, m)
        mods.append(decl)
        canon.append(entry)
    try:
        check_declarations(mods)
    except MbaError as exc:
        raise MbaError(f"{source}: {exc}") from None
    used = {c for m in mods for c in m.children}
    roots = [m.name for m in mods if m.name not in used]
    name = f.agent.name
    if name is None:
        name = Path(source).stem if source[:1] != "<" else "agent"
        if not name.isprintable() or not name:
            fail(source, AgentFile, data, ("agent", "name"), name, "a non-empty string",
                 error=MbaError)
    root = roots[-1] if f.agent.root is None else f.agent.root
    if root not in [m.name for m in mods]:
        fail(source, AgentFile, data, ("agent", "root"), root,
             ", ".join(m.name for m in mods), "is not a declared module", error=MbaError)
    if root in used:
        fail(source, AgentFile, data, ("agent", "root"), root,
             f"a module no composition uses ({', '.join(roots)})", "is a child of a composition",
             error=MbaError)
    canonical = {"agent": {"name": name, "root": root, "doc": f.agent.doc}, "module": canon}
    return Declaration(canonical, mods, source)


def _module(source, data, k, m):
    """The module declaration of the validated table ``m`` (the ``k``-th of ``data``) and
    its canonical form; what its expressions and context say is checked here."""
    table = data["module"][k]
    name, kind, doc = m.name, m.kind, m.doc
    at = f"{source}: {where(AgentFile, data, ('module', k))}"
    # expected first: the other fields may name it
    expected = None
    exp_raw = table.get("expected")
    if isinstance(exp_raw, dict):
        expected = RuleTable(exp_raw, f"{at}: expected")
        exp_canon = expected.to_dict()
    elif exp_raw is not None:
        expected = Expression(exp_raw, f"{at}: expected", names=_names(False))
        exp_canon = expected.text
    names = _names(expected is not None)
    exprs = tuple(Expression(x, f"{at}: inputs[{j}]", names=names, expected=expected)
                  for j, x in enumerate(m.inputs))
    ranges = tuple((lo, hi) for lo, hi in m.ranges)
    if len(ranges) != len(exprs):
        raise MbaError(f"{at}: ranges has {len(ranges)} pairs for {len(exprs)} inputs; "
                       "allowed: one [low, high] pair per input")
    reward, judges, rew_canon = _reward(at, table["reward"], expected, names)
    oracle = None
    if m.oracle is not None:
        orc = Expression(m.oracle, f"{at}: oracle", names=names, expected=expected)
        oracle, orc_canon = orc, orc.text
    elif expected is not None:
        oracle = expected if rew_canon["rule"] == "expected_output" else steer_oracle(expected)
        orc_canon = None
    else:
        orc_canon = None
    learning = set_keys(m.learning)
    check_arm(source, f"{where(AgentFile, data, ('module', k))}: learning", learning)
    try:                        # the shape it sets, on the built-in defaults
        shape = AgentConfig().module(name, len(exprs), ranges, 0, learning).shape
    except MbaError as exc:
        raise MbaError(f"{at}: learning: {str(exc).split(': ', 2)[-1]}") from None
    for j, (lo, hi) in enumerate(ranges):
        try:                    # the normaliser's gain register must hold the range's gain
            normaliser_scale(lo, hi, shape.width)
        except MbaError as exc:
            raise MbaError(f"{at}: ranges[{j}] = [{lo}, {hi}]: {exc}; allowed: a wider range "
                           "(or a smaller width)") from None
    entry = {"name": name, "kind": kind, "doc": doc, "inputs": [e.text for e in exprs],
             "ranges": [list(r) for r in ranges], "reward": rew_canon,
             "learning": dict(sorted(learning.items()))}
    if expected is not None:
        entry["expected"] = exp_canon
    if orc_canon is not None:
        entry["oracle"] = orc_canon

    def inputs_fn(s, senses, _exprs=exprs):
        return tuple(e(s, senses) for e in _exprs)

    common = dict(ranges=ranges, judges=judges, oracle=oracle, doc=doc, expected=expected,
                  learning=tuple(sorted(learning.items())))
    if kind == "primitive":
        return Primitive(name, inputs_fn, reward, **common), entry
    children = list(m.children)
    if name in children:
        raise MbaError(f"{at}: children: a composition cannot mix itself")
    if len(set(children)) != len(children):
        fail(source, AgentFile, data, ("module", k, "children"), children,
             f"{MIXERS[m.mixer]} different modules", error=MbaError)
    entry["children"] = children
    entry["mixer"] = m.mixer
    return Composition(name, inputs_fn, reward, children=tuple(children), **common), entry


def _names(with_expected):
    return NAMES if with_expected else tuple(n for n in NAMES if n != "expected")


def _reward(at, table, expected, names):
    """The reward function of a validated reward table (:class:`ChangeReward` or
    :class:`ExpectedOutputReward`), its judges and its canonical form."""
    rule = table["rule"]
    judges, default_tol, needs_expected = REWARD_RULES[rule]
    if needs_expected and expected is None:
        raise MbaError(f"{at}: reward.rule = {rule!r} needs the module's expected value; "
                       "allowed: an expected field (an expression or a rule table)")
    tol = Expression(table.get("tolerance", default_tol), f"{at}: reward.tolerance",
                     names=SENSES_NAMES)
    canon = {"rule": rule, "tolerance": tol.text}
    if rule == "change":
        q = Expression(table["quantity"], f"{at}: reward.quantity", names=names,
                       expected=expected)
        canon["quantity"] = q.text
        return change_reward(q, tol), judges, canon
    return expected_output_reward(expected, tol), judges, canon
