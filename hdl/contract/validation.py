"""One way to check the files users write: pydantic models, one error line per mistake.

Every TOML file a user writes (agent configuration, agent declaration, scenario, sweep)
is described by a :class:`Table` model; :func:`validate` checks a parsed file against
it and turns pydantic's first error into one line, raised as the caller's error class
(the world raises its own ``WorldError``)::

    FILE: WHERE = VALUE is not allowed; allowed: WHAT
    FILE: WHERE has N items; allowed: WHAT
    FILE: unknown key 'KEY' in TABLE; allowed: KEY, KEY, ...
    FILE: missing key 'KEY' in TABLE; required: KEY, KEY, ...

WHERE is the TOML table and the key as a user reads the file: ``[senses] rho1``,
``[world] boxes[0].size``, ``module cruise: reward.rule`` (an item of an array of
tables is named by its model's :meth:`Table.label`). WHAT comes from the field: an
:class:`Allowed` text, else its type and bounds (with its :class:`Unit`). A check that
needs more than one field raises :func:`mistake` inside a validator; a check that
needs more than the file (paths, the normaliser's gain) calls :func:`fail` after.
The same models give the JSON Schemas of ``mba schema`` (:func:`json_schema`).

Pure Python and pydantic: ``sim.world`` may import this module and nothing else of
``hdl`` (the import-linter contracts of ``pyproject.toml``).
"""

from __future__ import annotations

import tomllib
import types
import typing
from dataclasses import dataclass
from pathlib import Path

import annotated_types as at
from pydantic import BaseModel, ConfigDict, Tag, TypeAdapter, ValidationError
from pydantic_core import PydanticCustomError


__all__ = ["Table", "Allowed", "Unit", "validate", "mistake", "fail", "said", "where", "show",
           "show_key", "number_text", "read_text", "parse_toml", "json_schema",
           "SCHEMA_DIALECT"]

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


@dataclass(frozen=True)
class Allowed:
    """Field metadata: what an error message says is allowed there. An error anywhere
    inside such a field names the field and its whole value."""

    text: str


@dataclass(frozen=True)
class Unit:
    """Field metadata: the unit of a number, in messages (the docs say it too)."""

    text: str


class Table(BaseModel):
    """A table of a user's file: unknown keys, wrong types, NaN and infinities are
    mistakes; the attribute docstrings are the schema's descriptions."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True,
                              use_attribute_docstrings=True, hide_input_in_errors=False)

    #: The key whose value may stand for the whole table (a wall's points).
    shorthand: typing.ClassVar[str | None] = None

    @classmethod
    def label(cls, key, index, item):
        """How a message names item ``index`` (0-based) of the array of tables ``key``
        whose raw table is ``item``."""
        return f"[[{key}]] number {index + 1}"


# ---------------------------------------------------------------------- values
def show(value, limit=60, quote=True, depth=0):
    """A value as TOML-like text for a message: one line, at most ``limit`` characters;
    ``quote=False`` shows a string without quotes, escaped."""
    if isinstance(value, str):
        text = repr(value) if quote else value.encode("unicode_escape").decode("ascii")
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, int) and value.bit_length() > 128:
        text = f"<an integer of {len(str(value))} digits>" if value.bit_length() < 14000 \
            else "<a huge integer>"
    elif depth > 5:
        text = "..."
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{show_key(k)} = {show(v, limit, True, depth + 1)}"
                               for k, v in list(value.items())[:8]) + "}"
    elif isinstance(value, list):
        text = "[" + ", ".join(show(v, limit, True, depth + 1) for v in value[:8]) + "]"
    else:
        text = str(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def show_key(key):
    """A key or a name for a message: as is if it is printable, else escaped; short."""
    text = str(key)
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= 60 else text[:57] + "..."


def number_text(x):
    """A bound for a message: ``40`` for 40.0, ``1000000`` for 1e6, else as Python
    writes it."""
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return str(x)


# ---------------------------------------------------------------------- where
def _unwrap(ann):
    """``(type, metadata)`` of an annotation, ``Annotated`` taken apart."""
    meta = []
    while typing.get_origin(ann) is typing.Annotated:
        meta = list(ann.__metadata__) + meta
        ann = ann.__origin__
    return ann, meta


def _model(ann):
    ann = _unwrap(ann)[0]
    return ann if isinstance(ann, type) and issubclass(ann, Table) else None


def _tables(ann):
    """The table model of ``ann``, or of the first table of a union (for its label)."""
    members = _members(ann) or {}
    return _model(ann) or next((_model(m) for m in members.values() if _model(m)), None)


def _members(ann):
    """The members of a union (``Tag`` name -> annotation), else None."""
    ann = _unwrap(ann)[0]
    if typing.get_origin(ann) not in (typing.Union, types.UnionType):
        return None
    out = {}
    for m in typing.get_args(ann):
        base, meta = _unwrap(m)
        tag = next((x.tag for x in meta if isinstance(x, Tag)), None)
        model = _model(base)
        names = [tag] if tag else []
        if model is not None:           # a class name, or a discriminator's value
            names.append(model.__name__)
            names += [a for f in model.model_fields.values()
                      if typing.get_origin(f.annotation) is typing.Literal
                      for a in typing.get_args(f.annotation)]
        for name in names:
            out[name] = m
    return out


def _item(ann):
    """The item annotation of ``list[X]`` or ``dict[str, X]`` (and which), else None."""
    ann = _unwrap(ann)[0]
    origin, args = typing.get_origin(ann), typing.get_args(ann)
    if origin is list:
        return "list", args[0]
    if origin is dict:
        return "dict", args[1]
    return None


def _field(model, key):
    """The field of ``model`` that file key ``key`` sets, or None."""
    for name, f in model.model_fields.items():
        if (f.alias or name) == key:
            return f
    return None


def _get(value, part):
    try:
        return value[part]
    except (KeyError, IndexError, TypeError):
        return None


@dataclass
class _Place:
    """Where a walk along a loc has got to."""

    header: str = ""               # "[senses]", "[modules.cruise]", "module cruise"
    path: str = ""                 # "boxes[0].size", "reward.rule"
    label: bool = False            # the header is a label ("module cruise"), not [table]
    model: type | None = None      # the table the walk is in, if it is in one
    ann: object = None             # the annotation of the value there
    meta: tuple = ()               # its metadata (Allowed, Unit, bounds)
    value: object = None           # the raw value there
    done: bool = False             # stopped at a field that says what it allows

    def key(self, part):
        if isinstance(part, int):
            self.path += f"[{part}]"
        else:
            self.path += ("." if self.path else "") + show_key(part)

    def text(self):
        if not self.path:
            return self.header
        if not self.header:
            return self.path
        return self.header + (": " if self.label else " ") + self.path

    def table_text(self):
        """This place as a table: ``in [world]``, ``in module cruise: reward``."""
        return f"in {self.text()}" if self.text() else "at the top level"


def _step(p, part, loc_rest):
    """Take one step of a loc; returns how many more parts it used."""
    if p.model is not None:
        f = _field(p.model, part)
        if part == p.model.shorthand and not isinstance(p.value, dict):
            p.ann, p.meta = f.annotation if f else None, tuple(f.metadata) if f else ()
            p.model = None                  # the table written as its one key's value
            return 0
        if f is None:                       # an unknown key, or a validator's own key
            p.key(part)
            p.value, p.model, p.ann = _get(p.value, part), None, None
            return 0
        p.value, p.ann, p.meta = _get(p.value, part), f.annotation, tuple(f.metadata)
        sub = _model(f.annotation)
        if sub is not None and not p.header and not p.path:
            p.header, p.model = f"[{part}]", sub
            return 0
        item = _item(f.annotation)
        if item and _tables(item[1]) and not p.header and not p.path and loc_rest:
            nxt = loc_rest[0]
            p.value, p.ann, p.meta = _get(p.value, nxt), item[1], ()
            p.model = _model(item[1])
            if item[0] == "dict":
                p.header = f"[{part}.{show_key(nxt)}]"
            else:
                p.header = _tables(item[1]).label(part, nxt, p.value)
                p.label = True
            return 1
        p.key(part)
        p.model = sub
        return 0
    p.key(part)
    p.value = _get(p.value, part)
    if p.ann is not None:
        members = _members(p.ann)
        item = _item(p.ann)
        if item:
            p.ann, p.meta = item[1], ()
        elif members is None:
            p.ann = None
        p.model = _model(p.ann)
    return 0


def _skip_tag(p, part):
    """A union's tag in a loc (``'composition'``, ``'table'``): no key of the file."""
    members = _members(p.ann) if p.ann is not None else None
    if members is None or part not in members:
        return False
    p.ann = members[part]
    p.meta += tuple(_unwrap(p.ann)[1])
    p.model = _model(p.ann)
    return True


def _holds_tables(ann):
    """Whether ``ann`` is a table or holds tables: errors in those name their own keys."""
    item = _item(ann) if ann is not None else None
    return ann is not None and bool(_tables(ann) or (item and _tables(item[1])))


def _walk(model, data, loc, stop=True):
    p = _Place(model=model, value=data)
    i = 0
    while i < len(loc):
        part = loc[i]
        if not _skip_tag(p, part):
            i += _step(p, part, loc[i + 1:])
        p.meta += tuple(_unwrap(p.ann)[1]) if p.ann is not None else ()
        if stop and i < len(loc) - 1 and any(isinstance(m, Allowed) for m in p.meta) \
                and not _holds_tables(p.ann):
            p.done = True
            return p
        i += 1
    return p


def where(model, data, loc):
    """How a message names ``loc`` (keys and indices from the file's root) of ``data``,
    a file read as ``model``."""
    return _walk(model, data, tuple(loc)).text()


# ---------------------------------------------------------------------- allowed
_BOUNDS = {at.Gt: (">", "gt"), at.Ge: (">=", "ge"), at.Lt: ("<", "lt"), at.Le: ("<=", "le")}


def _bounds_text(meta):
    lo = hi = None
    for m in meta:
        for cls, (op, attr) in _BOUNDS.items():
            if isinstance(m, cls):
                if op[0] == ">":
                    lo = (op, getattr(m, attr))
                else:
                    hi = (op, getattr(m, attr))
    if lo and hi and lo[0] == ">=" and hi[0] == "<=":
        return f" from {number_text(lo[1])} to {number_text(hi[1])}"
    parts = [f"{b[0]} {number_text(b[1])}" for b in (lo, hi) if b]
    return (" " + " and ".join(parts)) if parts else ""


def _allowed(ann, meta, key=None):
    """What is allowed at a place: its :class:`Allowed` text, else its type's words."""
    for m in meta:
        if isinstance(m, Allowed):
            return m.text
    unit = next((f" ({m.text})" for m in meta if isinstance(m, Unit)), "")
    base = _unwrap(ann)[0] if ann is not None else None
    if base is float:
        return f"a number{_bounds_text(meta)}{unit}"
    if base is int:
        return f"an integer{_bounds_text(meta)}{unit}"
    if base is str:
        return "a string"
    if base is bool:
        return "true or false"
    if typing.get_origin(base) is typing.Literal:
        return ", ".join(str(a) for a in typing.get_args(base))
    if _model(base) is not None:
        return f"a table [{key}]" if key else "a table"
    item = _item(base) if base is not None else None
    if item and _model(item[1]):
        return f"tables [[{key}]]" if item[0] == "list" else f"tables [{key}.NAME]"
    return "a value of the documented form (docs/inputs.md)"


def _keys(model, top=False):
    """The keys of a table; at the top level its tables as TOML writes their headers."""
    out = []
    for n, f in model.model_fields.items():
        key, base, item = f.alias or n, _unwrap(f.annotation)[0], _item(f.annotation)
        if top and _model(base):
            key = f"[{key}]"
        elif top and item and item[0] == "list" and _tables(item[1]):
            key = f"[[{key}]]"
        elif top and item and item[0] == "dict":
            key = f"[{key}.NAME]" if _tables(item[1]) else f"[{key}]"
        out.append(key)
    return out


# ---------------------------------------------------------------------- messages
def mistake(problem, allowed, *, key=(), value=None):
    """An error for a validator to raise: ``key`` (inside the validated value) ``=
    value problem; allowed: allowed`` (``problem`` e.g. "is outside the world")."""
    return PydanticCustomError("mba", "{problem}", {"problem": problem, "allowed": allowed,
                                                    "key": tuple(key), "value": value})


def _message(model, data, err):
    kind, loc, ctx = err["type"], tuple(err["loc"]), err.get("ctx") or {}
    if kind == "mba":
        p = _walk(model, data, loc + tuple(ctx["key"]), stop=False)
        return said(p.text(), ctx["value"], ctx["allowed"], ctx["problem"])

    if kind in ("extra_forbidden", "missing"):
        p = _walk(model, data, loc[:-1])
        table = p.model or _model(p.ann)
        if kind == "extra_forbidden":
            keys = _keys(table, top=not p.text()) if table else ["none"]
            return (f"unknown key '{show_key(loc[-1])}' {p.table_text()}; allowed: "
                    f"{', '.join(keys)}")
        req = [f.alias or n for n, f in table.model_fields.items() if f.is_required()] \
            if table else [loc[-1]]
        return f"missing key '{show_key(loc[-1])}' {p.table_text()}; required: {', '.join(req)}"
    p = _walk(model, data, loc)
    last = loc[-1] if loc else None
    if p.header and not p.path and not p.label:        # a table's key given a value
        p.header, p.path = "", show_key(last)
    if kind == "union_tag_invalid" and not p.done:
        p.key(ctx["discriminator"].strip("'"))
        tags = ctx["expected_tags"].replace("'", "")
        return said(p.text(), ctx["tag"], tags)
    allowed = _allowed(p.ann, p.meta, last if isinstance(last, str) else None)
    if kind in ("too_long", "too_short") and not p.done and _holds_tables(p.ann):
        return f"{p.text()} has {ctx['actual_length']} items; allowed: {allowed}"
    return said(p.text(), p.value, allowed)


def validate(model, data, source, error):
    """``data`` (a parsed file) as ``model``; a mistake raises ``error`` with one line
    naming ``source``, the table, the key and what is allowed."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise error(f"{source}: {_message(model, data, exc.errors()[0])}") from None
    except RecursionError:
        raise error(f"{source}: values nested too deeply; allowed: the documented form "
                    "(docs/inputs.md)") from None


def fail(source, model, data, loc, value, allowed, problem="is not allowed", *, error):
    """Raise the one line of a mistake found after validation (a check that needs more
    than the file): ``loc`` names the place as in :func:`where`."""
    raise error(f"{source}: {said(where(model, data, loc), value, allowed, problem)}")


def said(place, value, allowed, problem="is not allowed"):
    """The words of one mistake: ``PLACE = VALUE PROBLEM; allowed: ALLOWED``."""
    return f"{place} = {show(value)} {problem}; allowed: {allowed}"


# ---------------------------------------------------------------------- reading
def read_text(path, what, error):
    """The text of a file a user gives (``what`` it is, for messages: "configuration",
    "scenario"); UTF-8, a byte order mark allowed. One line on any failure."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise error(f"{path}: no such {what} file") from None
    except (OSError, ValueError) as exc:
        raise error(f"{path}: cannot read the {what} file: "
                    f"{getattr(exc, 'strerror', None) or exc}") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not a UTF-8 text file (byte {exc.start}); allowed: a TOML "
                    f"{what} file") from None


def parse_toml(text, source, what, error):
    """``tomllib.loads`` with its failures as one line naming ``source``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{source}: not valid TOML here: arrays or tables nested too deeply; "
                    f"allowed: a {what} file") from None
    except ValueError as exc:      # an integer of more than 4300 digits
        raise error(f"{source}: not valid TOML here: {str(exc).split(';')[0]}") from None


# ---------------------------------------------------------------------- schemas
def json_schema(model, title, description):
    """The JSON Schema of a file read as ``model`` (what ``mba schema`` prints)."""
    schema = TypeAdapter(model).json_schema(mode="validation")
    return {"$schema": SCHEMA_DIALECT, "title": title, "description": description,
            **{k: v for k, v in schema.items() if k not in ("title", "description")}}
