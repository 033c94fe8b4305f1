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

from hdl.contract.errors import MbaError
from hdl.contract.params import normaliser_scale
from .config import AgentConfig, learning_table, parse_toml, read_toml_text, show_value
from .template import Composition, Primitive
from .vocabulary import (NAMES, REWARD_RULES, SENSES_NAMES, Expression, RuleTable,
                         change_reward, expected_output_reward, steer_oracle)

__all__ = ["Declaration", "load_declaration", "parse_declaration", "declaration_from_dict",
           "paper_declaration", "declared_modules", "BUILTIN_AGENTS", "check_declarations",
           "MIXERS"]

#: Built-in declarations: name -> file.
BUILTIN_DIR = Path(__file__).resolve().parent / "agents"
BUILTIN_AGENTS = {"mba": BUILTIN_DIR / "mba.toml"}
#: The mixers a composition may name (eqs. 16 and 19: two children).
MIXERS = {"pair": 2}
#: Most modules of an agent: the coprocessor's decoder windows below its global one
#: (``hdl.rtl.coprocessor.MAX_DECODERS``; a test holds the two equal).
MAX_MODULES = 15

_TOP = ("agent", "module")
_AGENT_KEYS = ("name", "root", "doc")
_MODULE_KEYS = ("name", "kind", "doc", "inputs", "ranges", "expected", "reward", "oracle",
                "children", "mixer", "learning")
_KINDS = ("primitive", "composition")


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
            raise MbaError(f"agent {show_value(text)} is not allowed; allowed: a built-in "
                           f"declaration ({', '.join(BUILTIN_AGENTS)}) or a declaration "
                           "file (.toml)")
    return parse_declaration(read_toml_text(path, "agent declaration"), str(path))


def parse_declaration(text, source="<string>"):
    """Parse declaration TOML text (see the module docstring)."""
    return declaration_from_dict(parse_toml(text, source, "an agent declaration"), source)


def declaration_from_dict(data, source="<dict>"):
    """Validate a declaration given as a dict (as TOML gives it, or :meth:`to_dict`)."""
    if not isinstance(data, dict):
        raise MbaError(f"{source}: an agent declaration is a table, not {type(data).__name__}")
    for key in data:
        if key not in _TOP:
            raise MbaError(f"{source}: unknown key {show_value(key)}; allowed: [agent], "
                           "[[module]]")
    agent = data.get("agent", {})
    if not isinstance(agent, dict):
        raise MbaError(f"{source}: [agent] must be a table")
    for key in agent:
        if key not in _AGENT_KEYS:
            raise MbaError(f"{source}: [agent] unknown key {show_value(key)}; allowed: "
                           f"{', '.join(_AGENT_KEYS)}")
    tables = data.get("module")
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise MbaError(f"{source}: no modules; allowed: one [[module]] table per module")
    if len(tables) > MAX_MODULES:
        raise MbaError(f"{source}: {len(tables)} modules; allowed: 1 to {MAX_MODULES} (one "
                       "decoder each on the coprocessor)")
    mods, canon = [], []
    for k, table in enumerate(tables):
        decl, entry = _module(source, k, table)
        mods.append(decl)
        canon.append(entry)
    try:
        check_declarations(mods)
    except MbaError as exc:
        raise MbaError(f"{source}: {exc}") from None
    used = {c for m in mods for c in m.children}
    roots = [m.name for m in mods if m.name not in used]
    name = agent.get("name", Path(source).stem if source[:1] != "<" else "agent")
    if not isinstance(name, str) or not name.isprintable() or not name:
        raise MbaError(f"{source}: [agent] name = {show_value(name)} is not allowed; allowed: "
                       "a non-empty string")
    root = agent.get("root", roots[-1] if roots else None)
    if not isinstance(root, str) or root not in [m.name for m in mods]:
        raise MbaError(f"{source}: [agent] root = {show_value(root)} is not a declared module; "
                       f"declared: {', '.join(m.name for m in mods)}")
    if root in used:
        raise MbaError(f"{source}: [agent] root = {root!r} is a child of a composition; allowed: "
                       f"a module no composition uses ({', '.join(roots)})")
    doc = agent.get("doc", "")
    if not isinstance(doc, str):
        raise MbaError(f"{source}: [agent] doc must be a string")
    canonical = {"agent": {"name": name, "root": root, "doc": doc}, "module": canon}
    return Declaration(canonical, mods, source)


def _module(source, k, table):
    raw_name = table.get("name")
    if not isinstance(raw_name, str) or not raw_name.isidentifier():
        raise MbaError(f"{source}: module {k + 1}: name = {show_value(raw_name)} is not "
                       "allowed; allowed: an identifier (letters, digits, _)")
    name = raw_name
    at = f"{source}: module {name}"
    for key in table:
        if key not in _MODULE_KEYS:
            raise MbaError(f"{at}: unknown field {show_value(key)}; allowed: "
                           f"{', '.join(_MODULE_KEYS)}")
    kind = table.get("kind")
    if kind not in _KINDS:
        raise MbaError(f"{at}: kind = {show_value(kind)} is not allowed; allowed: "
                       f"{', '.join(_KINDS)}")
    doc = table.get("doc", "")
    if not isinstance(doc, str):
        raise MbaError(f"{at}: doc must be a string")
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
    inputs = table.get("inputs")
    if not isinstance(inputs, list) or not 1 <= len(inputs) <= 8:
        raise MbaError(f"{at}: inputs = {show_value(inputs)} is not allowed; allowed: a list "
                       "of 1 to 8 expressions, one per decoder input")
    exprs = tuple(Expression(x, f"{at}: inputs[{j}]", names=names, expected=expected)
                  for j, x in enumerate(inputs))
    ranges = _ranges(at, table.get("ranges"), len(exprs))
    reward, judges, rew_canon = _reward(at, table.get("reward"), expected, names)
    oracle = None
    if table.get("oracle") is not None:
        orc = Expression(table["oracle"], f"{at}: oracle", names=names, expected=expected)
        oracle, orc_canon = orc, orc.text
    elif expected is not None:
        oracle = expected if rew_canon["rule"] == "expected_output" else steer_oracle(expected)
        orc_canon = None
    else:
        orc_canon = None
    learning = table.get("learning", {})
    if not isinstance(learning, dict):
        raise MbaError(f"{at}: learning must be a table of configuration keys")
    learning = learning_table(source, f"module {name}: learning", learning, True,
                              extra=("lfsr_seed",))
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
    children = table.get("children")
    mixer = table.get("mixer")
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
        for key in ("children", "mixer"):
            if table.get(key) is not None:
                raise MbaError(f"{at}: {key} is not allowed for a primitive; allowed: "
                               "children and mixer of a composition")
        return Primitive(name, inputs_fn, reward, **common), entry
    mixer = "pair" if mixer is None else mixer
    if not isinstance(mixer, str) or mixer not in MIXERS:
        raise MbaError(f"{at}: mixer = {show_value(mixer)} is not allowed; allowed: "
                       f"{', '.join(MIXERS)}")
    want = MIXERS[mixer]
    if not isinstance(children, list) or len(children) != want or \
            not all(isinstance(c, str) for c in children):
        raise MbaError(f"{at}: children = {show_value(children)} is not allowed; allowed: "
                       f"a list of {want} module names (mixer {mixer})")
    if name in children:
        raise MbaError(f"{at}: children: a composition cannot mix itself")
    if len(set(children)) != len(children):
        raise MbaError(f"{at}: children = {show_value(children)} is not allowed; allowed: "
                       f"{want} different modules")
    entry["children"] = list(children)
    entry["mixer"] = mixer
    return Composition(name, inputs_fn, reward, children=tuple(children), **common), entry


def _names(with_expected):
    return NAMES if with_expected else tuple(n for n in NAMES if n != "expected")


def _ranges(at, ranges, dims):
    if not isinstance(ranges, list) or not all(
            isinstance(r, list) and len(r) == 2 and
            all(isinstance(x, int) and not isinstance(x, bool) for x in r) for r in ranges):
        raise MbaError(f"{at}: ranges = {show_value(ranges)} is not allowed; allowed: a list "
                       "of [low, high] integer pairs, one per input")
    if len(ranges) != dims:
        raise MbaError(f"{at}: ranges has {len(ranges)} pairs for {dims} inputs; allowed: "
                       "one [low, high] pair per input")
    for j, (lo, hi) in enumerate(ranges):
        if lo >= hi:
            raise MbaError(f"{at}: ranges[{j}] = [{show_value(lo)}, {show_value(hi)}] is "
                           "empty; allowed: low < high")
        if not -32768 <= lo < hi <= 32767:
            raise MbaError(f"{at}: ranges[{j}] = [{show_value(lo)}, {show_value(hi)}] is out "
                           "of range; allowed: -32768 <= low < high <= 32767 (16-bit inputs)")
    return tuple((lo, hi) for lo, hi in ranges)


def _reward(at, table, expected, names):
    if not isinstance(table, dict):
        raise MbaError(f"{at}: reward = {show_value(table)} is not allowed; allowed: a table "
                       f"with rule = {' or '.join(map(repr, REWARD_RULES))}")
    rule = table.get("rule")
    if not isinstance(rule, str) or rule not in REWARD_RULES:
        raise MbaError(f"{at}: reward.rule = {show_value(rule)} is not allowed; allowed: "
                       f"{', '.join(REWARD_RULES)}")
    judges, default_tol, needs_expected = REWARD_RULES[rule]
    allowed = ("rule", "tolerance") + (("quantity",) if rule == "change" else ())
    for key in table:
        if key not in allowed:
            raise MbaError(f"{at}: reward.{key} is not allowed with rule {rule!r}; allowed: "
                           f"{', '.join(allowed)}")
    if needs_expected and expected is None:
        raise MbaError(f"{at}: reward.rule = {rule!r} needs the module's expected value; "
                       "allowed: an expected field (an expression or a rule table)")
    tol = Expression(table.get("tolerance", default_tol), f"{at}: reward.tolerance",
                     names=SENSES_NAMES)
    canon = {"rule": rule, "tolerance": tol.text}
    if rule == "change":
        if "quantity" not in table:
            raise MbaError(f"{at}: reward.quantity is missing; allowed: the expression whose "
                           "|change| the rule judges (eqs. 12, 15)")
        q = Expression(table["quantity"], f"{at}: reward.quantity", names=names,
                       expected=expected)
        canon["quantity"] = q.text
        return change_reward(q, tol), judges, canon
    return expected_output_reward(expected, tol), judges, canon
