"""Checkpoints: every decoder's neuron table, every critic and actor weight, the
configuration, and a format version, in one ``.npz`` file.

Format (version 1): a numpy ``.npz`` archive written with :func:`numpy.savez` and read
with ``allow_pickle=False`` (so loading never runs code), holding

==================  =============================================================
``meta``            0-d unicode array: JSON text (below)
``NAME.table``      int64 (N, 3 + n): per neuron valid, T_j, Pr_j, C_j0..C_j,n-1
``NAME.v``          float64 (N,): the critic's weights (eq. 8)
``NAME.w``          float64 (N,): the actor's weights (eq. 11)
==================  =============================================================

for each module NAME. ``meta`` is ``{"format": "mba-checkpoint", "version": 1,
"config": {...} (AgentConfig.to_dict()), "agent": {...} (the agent's declaration,
:meth:`~firmware.declaration.Declaration.to_dict`; null for Python declarations; a
file without it was written before declarations were recorded, by the paper's MBA),
"modules": [{"name", "dims", "children",
"registers": {T_INI, T_MIN, PR_MIN, RATES, PRUNE_AT, LFSR}, "rng": numpy bit
generator state}, ...], "info": {...}}``; ``info`` holds the training record
(episodes so far, per-episode summaries). Traces are not saved: a checkpoint is taken
between episodes, where they are cleared anyway.

Files are written atomically (:mod:`hdl.contract.fileio`): a failed or interrupted write leaves
the previous file as it was. A missing, corrupt, truncated, foreign or mismatched
file raises :class:`~hdl.contract.errors.MbaError` with one line.
"""

from __future__ import annotations

import io
import json
import struct
import tokenize
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hdl.contract.errors import MbaError
from hdl.contract.fileio import OutputKind, atomic_write_bytes
from hdl.contract.params import MAX_DIMS
from hdl.contract.validation import show
from .config import config_from_dict
from .declaration import declaration_from_dict, paper_declaration

__all__ = ["FORMAT", "VERSION", "Checkpoint", "save_checkpoint", "load_checkpoint",
           "restore", "checkpoint_of", "is_checkpoint", "CHECKPOINT_KIND"]

FORMAT = "mba-checkpoint"
VERSION = 1
_REGISTERS = ("T_INI", "T_MIN", "PR_MIN", "RATES", "PRUNE_AT", "LFSR")


@dataclass
class Checkpoint:
    """A loaded (validated) checkpoint."""

    config: object
    modules: list             # [{"name", "dims", "children"}]
    states: dict              # name -> {"table", "registers", "v", "w", "rng"}
    info: dict = field(default_factory=dict)
    source: str = "<memory>"
    declaration: object = None   # the Declaration it was trained with (None: Python's)

    @property
    def names(self):
        return [m["name"] for m in self.modules]


def checkpoint_of(agent, info=None):
    """The agent's state as a :class:`Checkpoint` (reads every decoder's table)."""
    mods = [{"name": d.name, "dims": d.dims, "children": list(d.children)}
            for d in agent.declarations]
    return Checkpoint(agent.config, mods, agent.state(), dict(info or {}),
                      declaration=agent.declaration)


def save_checkpoint(path, agent_or_checkpoint, info=None):
    """Write a checkpoint of an agent (or a :class:`Checkpoint`) to ``path``, atomically."""
    ck = agent_or_checkpoint
    if not isinstance(ck, Checkpoint):
        ck = checkpoint_of(ck, info)
    elif info is not None:
        ck = Checkpoint(ck.config, ck.modules, ck.states, dict(info), ck.source,
                        ck.declaration)
    meta = {"format": FORMAT, "version": VERSION, "config": ck.config.to_dict(),
            "agent": None if ck.declaration is None else ck.declaration.to_dict(),
            "modules": [], "info": ck.info}
    arrays = {}
    for m in ck.modules:
        st = ck.states[m["name"]]
        meta["modules"].append({**m, "registers": {k: int(v) for k, v in st["registers"].items()},
                                "rng": st["rng"]})
        arrays[f"{m['name']}.table"] = np.asarray(st["table"], dtype=np.int64)
        arrays[f"{m['name']}.v"] = np.asarray(st["v"], dtype=np.float64)
        arrays[f"{m['name']}.w"] = np.asarray(st["w"], dtype=np.float64)
    buf = io.BytesIO()
    np.savez(buf, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
    atomic_write_bytes(path, buf.getvalue())


def is_checkpoint(path):
    """Whether ``path`` is an mba checkpoint of any version: an ``.npz`` archive whose
    ``meta`` text carries the format marker (the kind of file ``mba train --out``
    overwrites without ``--force``, :mod:`hdl.contract.fileio`)."""
    try:
        with open(path, "rb") as f:
            if f.read(4) != b"PK\x03\x04":
                return False
        with zipfile.ZipFile(path) as zf:
            meta = _Members(zf, str(path)).meta()
        return isinstance(meta, dict) and meta.get("format") == FORMAT
    except Exception:  # noqa: BLE001 - unreadable, corrupt, foreign: not a checkpoint
        return False


#: What ``mba train --out`` may overwrite without ``--force``.
CHECKPOINT_KIND = OutputKind("an mba checkpoint (.npz)", is_checkpoint)

#: Largest ``meta`` text read (bytes of its unicode array).
_META_LIMIT = 64 << 20
#: What a file that numpy, zipfile, zlib or json cannot read raises; each means
#: "corrupt or truncated".
_CORRUPT = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, ValueError,
            OSError, KeyError, TypeError, IndexError, NotImplementedError, RuntimeError,
            OverflowError, MemoryError, SyntaxError, struct.error,
            tokenize.TokenError)          # numpy's .npy header parser tokenizes it


def load_checkpoint(path):
    """Read and validate a checkpoint file.

    Only the arrays its configuration needs are read, each after its header says that
    its shape and type are right; nothing is ever unpickled.

    Raises
    ------
    MbaError
        One line: missing, unreadable, corrupt or truncated, not a checkpoint, another
        format version, or contents that do not fit its own configuration.
    """
    path = Path(path)
    src = str(path)
    try:
        exists, is_dir = path.exists(), path.is_dir()
    except (OSError, ValueError):
        exists = is_dir = False
    if is_dir:
        raise MbaError(f"{src}: is a directory; allowed: a checkpoint file (.npz)")
    if not exists:
        raise MbaError(f"{src}: no such checkpoint file")
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
    except OSError as exc:
        raise MbaError(f"{src}: cannot read the checkpoint: {exc.strerror}") from None
    if magic != b"PK\x03\x04":
        raise MbaError(f"{src}: not an mba checkpoint (not an .npz archive)"
                       + (" (empty file)" if not magic else ""))
    try:
        with zipfile.ZipFile(path) as zf:
            members = _Members(zf, src)
            meta = members.meta()
            if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                raise MbaError(f"{src}: not an mba checkpoint (format "
                               f"{show(meta.get('format')) if isinstance(meta, dict) else None})")
            if meta.get("version") != VERSION:
                raise MbaError(f"{src}: checkpoint format version {show(meta.get('version'))}; "
                               f"this mba reads version {VERSION}")
            return _validate(src, meta, members.array)
    except MbaError:
        raise
    except _CORRUPT as exc:
        text = str(exc).splitlines()[0] if str(exc).strip() else "unreadable"
        raise MbaError(f"{src}: corrupt or truncated checkpoint ({type(exc).__name__}: "
                       f"{show(text, 120, quote=False)})") from None


class _Members:
    """The ``.npy`` members of an open ``.npz`` archive, read with their headers
    checked first."""

    def __init__(self, zf, src):
        self.zf, self.src = zf, src
        self.names = {n[:-4]: n for n in zf.namelist() if n.endswith(".npy")}

    def header(self, key):
        """(shape, dtype) of member ``key``, from its header only."""
        with self.zf.open(self.names[key]) as f:
            version = np.lib.format.read_magic(f)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(f)
            elif version == (2, 0):
                shape, _, dtype = np.lib.format.read_array_header_2_0(f)
            else:
                raise ValueError(f"unsupported .npy format version {version}")
        return shape, dtype

    def read(self, key):
        with self.zf.open(self.names[key]) as f:
            return np.lib.format.read_array(f, allow_pickle=False)

    def meta(self):
        if "meta" not in self.names:
            raise MbaError(f"{self.src}: not an mba checkpoint (no 'meta' entry)")
        shape, dtype = self.header("meta")
        if dtype.kind != "U" or shape != ():
            raise MbaError(f"{self.src}: not an mba checkpoint ('meta' is not text)")
        if dtype.itemsize > _META_LIMIT:
            raise MbaError(f"{self.src}: corrupt checkpoint: 'meta' is {dtype.itemsize} bytes; "
                           f"allowed: at most {_META_LIMIT}")
        try:
            return json.loads(str(self.read("meta")[()]))
        except RecursionError:
            raise MbaError(f"{self.src}: corrupt checkpoint: 'meta' is nested too deeply") from None

    def array(self, key, shape, kinds, what):
        """Member ``key``, which must have ``shape`` and a dtype kind in ``kinds``."""
        bad = f"{self.src}: corrupt checkpoint"
        if key not in self.names:
            raise MbaError(f"{bad}: no array '{key}'")
        shp, dtype = self.header(key)
        if dtype.hasobject:
            raise MbaError(f"{bad}: array '{key}' holds Python objects; allowed: {what} "
                           "(checkpoints are never unpickled)")
        if shp != shape:
            raise MbaError(f"{bad}: array '{key}' has shape {show(shp)}, its configuration "
                           f"needs {shape}")
        if dtype.kind not in kinds:
            raise MbaError(f"{bad}: array '{key}' is {dtype}; allowed: {what}")
        return self.read(key)


def _is_int(v, low, high):
    return isinstance(v, int) and not isinstance(v, bool) and low <= v < high


def _validate(src, meta, array):
    bad = f"{src}: corrupt checkpoint"
    for key in ("config", "modules", "info"):
        if key not in meta:
            raise MbaError(f"{bad}: 'meta' has no '{key}'")
    config = config_from_dict(meta["config"], f"{src} [config]")
    if "agent" not in meta:
        declaration = paper_declaration()      # written before declarations were recorded
    elif meta["agent"] is None:
        declaration = None
    else:
        declaration = declaration_from_dict(meta["agent"], f"{src} [agent]")
    mods = meta["modules"]
    if not isinstance(mods, list) or not mods:
        raise MbaError(f"{bad}: no modules")
    if declaration is not None and [m.get("name") if isinstance(m, dict) else None
                                    for m in mods] != [d.name for d in declaration.modules]:
        raise MbaError(f"{bad}: its modules are not those of its agent declaration "
                       f"({', '.join(d.name for d in declaration.modules)})")
    states, out_mods = {}, []
    for k, m in enumerate(mods):
        if not isinstance(m, dict) or not isinstance(m.get("name"), str) or \
                not m["name"].isprintable() or not m["name"] or \
                not _is_int(m.get("dims"), 1, MAX_DIMS + 1):
            raise MbaError(f"{bad}: module entry {k} is malformed; allowed: a name and "
                           f"dims (1 to {MAX_DIMS})")
        name, dims = m["name"], m["dims"]
        shown = name if len(name) <= 60 else name[:57] + "..."
        if name in states:
            raise MbaError(f"{bad}: module {shown} appears twice")
        children = m.get("children", [])
        if not isinstance(children, list) or not all(isinstance(c, str) for c in children):
            raise MbaError(f"{bad}: module {shown}: children must be a list of names")
        try:
            if declaration is not None:
                decl = declaration.modules[k]
                if decl.dims != dims or list(decl.children) != children:
                    raise MbaError(f"{dims} inputs and children {children}, its "
                                   f"declaration {decl.dims} and {list(decl.children)}")
                mc = config.module_of(decl, k)
            else:
                mc = config.module(name, dims, [(0, 660)] * dims, k)
        except MbaError as exc:
            raise MbaError(f"{bad}: module {shown}: {exc}") from None
        shape = mc.shape
        n = shape.neurons
        table = array(f"{name}.table", (n, 3 + dims), "iu", "integers")
        v = array(f"{name}.v", (n,), "f", "finite floating point")
        w = array(f"{name}.w", (n,), "f", "finite floating point")
        if table.size and (table[:, 0].min() < 0 or table[:, 0].max() > 1 or
                           table[:, 1].min() < 0 or table[:, 1].max() >= 1 << shape.tw or
                           table[:, 2].min() < 0 or table[:, 2].max() > 0xFFFF or
                           table[:, 3:].min() < 0 or table[:, 3:].max() >= 1 << shape.cw):
            raise MbaError(f"{bad}: '{name}.table' has values outside the decoder's formats")
        for key, a in ((f"{name}.v", v), (f"{name}.w", w)):
            if not np.all(np.isfinite(a)):
                raise MbaError(f"{bad}: array '{key}' is not finite floating point")
        regs = m.get("registers")
        if not isinstance(regs, dict) or sorted(regs) != sorted(_REGISTERS) or \
                not all(_is_int(v, 0, 1 << 32) for v in regs.values()):
            raise MbaError(f"{bad}: module {shown}: registers must be {', '.join(_REGISTERS)}, "
                           "each an integer 0 <= value < 2**32")
        rng = m.get("rng")
        if not _valid_rng(rng):
            raise MbaError(f"{bad}: module {shown}: no valid noise generator state; allowed: "
                           f"numpy's {_RNG_TYPE.__name__} state")
        states[name] = {"table": table.astype(np.int64), "registers": regs,
                        "v": v.astype(np.float64), "w": w.astype(np.float64), "rng": rng}
        out_mods.append({"name": name, "dims": dims, "children": list(children)})
    info = meta["info"] if isinstance(meta["info"], dict) else {}
    for key, ok, allowed in (
            ("episodes", lambda x: _is_int(x, 0, 1 << 63), "an integer >= 0"),
            ("seed", lambda x: _is_int(x, 0, 1 << 63), "an integer 0 <= seed < 2**63"),
            ("history", lambda x: isinstance(x, list), "a list"),
            ("backend", lambda x: isinstance(x, str), "a string")):
        if key in info and not ok(info[key]):
            raise MbaError(f"{bad}: info {key} = {show(info[key])} is not allowed; "
                           f"allowed: {allowed}")
    return Checkpoint(config, out_mods, states, info, src, declaration)


#: The noise generators' type (the agent's are :func:`numpy.random.default_rng`'s).
_RNG_TYPE = type(np.random.default_rng(0).bit_generator)


def _valid_rng(state):
    """Whether ``state`` is a state a fresh generator of the agent's type takes."""
    if not isinstance(state, dict) or state.get("bit_generator") != _RNG_TYPE.__name__:
        return False
    try:
        _RNG_TYPE().state = state
        return True
    except (ValueError, TypeError, KeyError, OverflowError, AttributeError):
        return False


def restore(agent, ck):
    """Load a checkpoint into an agent built with the same modules and shapes.

    Raises
    ------
    MbaError
        A mismatched checkpoint: other modules, inputs or decoder shapes.
    """
    src = ck.source
    mine, theirs_decl = agent.declaration, ck.declaration
    if mine is not None and theirs_decl is not None and mine != theirs_decl:
        raise MbaError(f"{src}: trained with the agent declaration {theirs_decl.name!r} "
                       f"({theirs_decl.digest[:12]}), not with this agent's {mine.name!r} "
                       f"({mine.digest[:12]}): {mine.difference(theirs_decl)}; allowed: the "
                       "declaration it was trained with (it is recorded in the checkpoint: "
                       "leave --agent out)")
    names = [d.name for d in agent.declarations]
    if ck.names != names:
        raise MbaError(f"{src}: mismatched checkpoint: it holds modules {', '.join(ck.names)}; "
                       f"this agent has {', '.join(names)}")
    for d, mc, m in zip(agent.declarations, agent.module_configs, ck.modules):
        if m["dims"] != d.dims or list(m["children"]) != list(d.children):
            raise MbaError(f"{src}: mismatched checkpoint: module {d.name} has {m['dims']} inputs "
                           f"and children {m['children']}; here {d.dims} and {list(d.children)}")
        n = ck.states[d.name]["table"].shape[0]
        theirs = ck.config.module_of(d).shape
        if theirs != mc.shape or n != mc.shape.neurons:
            raise MbaError(f"{src}: mismatched checkpoint: module {d.name}'s decoder is "
                           f"{_shape_text(theirs)} there, {_shape_text(mc.shape)} here")
    try:
        agent.load_state(ck.states)
    except (ValueError, TypeError, KeyError, IndexError, OverflowError, AttributeError) as exc:
        raise MbaError(f"{src}: corrupt checkpoint: {show(str(exc), 120, quote=False)}") \
            from None


def _shape_text(p):
    return f"N={p.neurons} n={p.dims} W={p.width} L={p.lanes} F_C={p.centre_frac}"
