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
"config": {...} (AgentConfig.to_dict()), "modules": [{"name", "dims", "children",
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
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hdl.contract.errors import MbaError
from hdl.contract.fileio import atomic_write_bytes
from .config import config_from_dict

__all__ = ["FORMAT", "VERSION", "Checkpoint", "save_checkpoint", "load_checkpoint",
           "restore", "checkpoint_of"]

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

    @property
    def names(self):
        return [m["name"] for m in self.modules]


def checkpoint_of(agent, info=None):
    """The agent's state as a :class:`Checkpoint` (reads every decoder's table)."""
    mods = [{"name": d.name, "dims": d.dims, "children": list(d.children)}
            for d in agent.declarations]
    return Checkpoint(agent.config, mods, agent.state(), dict(info or {}))


def save_checkpoint(path, agent_or_checkpoint, info=None):
    """Write a checkpoint of an agent (or a :class:`Checkpoint`) to ``path``, atomically."""
    ck = agent_or_checkpoint
    if not isinstance(ck, Checkpoint):
        ck = checkpoint_of(ck, info)
    elif info is not None:
        ck = Checkpoint(ck.config, ck.modules, ck.states, dict(info), ck.source)
    meta = {"format": FORMAT, "version": VERSION, "config": ck.config.to_dict(),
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


def load_checkpoint(path):
    """Read and validate a checkpoint file.

    Raises
    ------
    MbaError
        One line: missing, unreadable, corrupt or truncated, not a checkpoint, another
        format version, or contents that do not fit its own configuration.
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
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
        with np.load(path, allow_pickle=False) as npz:
            files = set(npz.files)
            if "meta" not in files:
                raise MbaError(f"{src}: not an mba checkpoint (no 'meta' entry)")
            meta_text = npz["meta"]
            if meta_text.dtype.kind != "U" or meta_text.shape != ():
                raise MbaError(f"{src}: not an mba checkpoint ('meta' is not text)")
            meta = json.loads(str(meta_text))
            if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                raise MbaError(f"{src}: not an mba checkpoint (format "
                               f"{meta.get('format') if isinstance(meta, dict) else None!r})")
            if meta.get("version") != VERSION:
                raise MbaError(f"{src}: checkpoint format version {meta.get('version')!r}; "
                               f"this mba reads version {VERSION}")
            arrays = {k: npz[k] for k in files if k != "meta"}
    except MbaError:
        raise
    except (zipfile.BadZipFile, EOFError, ValueError, OSError, KeyError,
            json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MbaError(f"{src}: corrupt or truncated checkpoint ({type(exc).__name__}: "
                       f"{str(exc).splitlines()[0] if str(exc) else 'unreadable'})") from None
    return _validate(src, meta, arrays)


def _validate(src, meta, arrays):
    bad = f"{src}: corrupt checkpoint"
    for key in ("config", "modules", "info"):
        if key not in meta:
            raise MbaError(f"{bad}: 'meta' has no '{key}'")
    config = config_from_dict(meta["config"], f"{src} [config]")
    mods = meta["modules"]
    if not isinstance(mods, list) or not mods:
        raise MbaError(f"{bad}: no modules")
    states, out_mods = {}, []
    for k, m in enumerate(mods):
        if not isinstance(m, dict) or not isinstance(m.get("name"), str) or \
                not isinstance(m.get("dims"), int):
            raise MbaError(f"{bad}: module entry {k} is malformed")
        name, dims = m["name"], m["dims"]
        try:
            mc = config.module(name, dims, [(0, 660)] * dims, k)
        except MbaError as exc:
            raise MbaError(f"{bad}: module {name}: {exc}") from None
        shape = mc.shape
        n = shape.neurons
        need = {f"{name}.table": (n, 3 + dims), f"{name}.v": (n,), f"{name}.w": (n,)}
        for key, shp in need.items():
            if key not in arrays:
                raise MbaError(f"{bad}: no array '{key}'")
            if arrays[key].shape != shp:
                raise MbaError(f"{bad}: array '{key}' has shape {arrays[key].shape}, its "
                               f"configuration needs {shp}")
        table = arrays[f"{name}.table"]
        if table.dtype.kind not in "iu":
            raise MbaError(f"{bad}: array '{name}.table' is not integer")
        if table.size and (table[:, 0].min() < 0 or table[:, 0].max() > 1 or
                           table[:, 1].min() < 0 or table[:, 1].max() >= 1 << shape.tw or
                           table[:, 2].min() < 0 or table[:, 2].max() > 0xFFFF or
                           table[:, 3:].min() < 0 or table[:, 3:].max() >= 1 << shape.cw):
            raise MbaError(f"{bad}: '{name}.table' has values outside the decoder's formats")
        for key in (f"{name}.v", f"{name}.w"):
            a = arrays[key]
            if a.dtype.kind != "f" or not np.all(np.isfinite(a)):
                raise MbaError(f"{bad}: array '{key}' is not finite floating point")
        regs = m.get("registers")
        if not isinstance(regs, dict) or sorted(regs) != sorted(_REGISTERS) or \
                not all(isinstance(v, int) and 0 <= v < 1 << 32 for v in regs.values()):
            raise MbaError(f"{bad}: module {name}: registers must be {', '.join(_REGISTERS)}")
        rng = m.get("rng")
        if not isinstance(rng, dict) or "bit_generator" not in rng:
            raise MbaError(f"{bad}: module {name}: no noise generator state")
        states[name] = {"table": table.astype(np.int64), "registers": regs,
                        "v": arrays[f"{name}.v"].astype(np.float64),
                        "w": arrays[f"{name}.w"].astype(np.float64), "rng": rng}
        out_mods.append({"name": name, "dims": dims,
                         "children": list(m.get("children", []))})
    info = meta["info"] if isinstance(meta["info"], dict) else {}
    return Checkpoint(config, out_mods, states, info, src)


def restore(agent, ck):
    """Load a checkpoint into an agent built with the same modules and shapes.

    Raises
    ------
    MbaError
        A mismatched checkpoint: other modules, inputs or decoder shapes.
    """
    src = ck.source
    names = [d.name for d in agent.declarations]
    if ck.names != names:
        raise MbaError(f"{src}: mismatched checkpoint: it holds modules {', '.join(ck.names)}; "
                       f"this agent has {', '.join(names)}")
    for d, mc, m in zip(agent.declarations, agent.module_configs, ck.modules):
        if m["dims"] != d.dims or list(m["children"]) != list(d.children):
            raise MbaError(f"{src}: mismatched checkpoint: module {d.name} has {m['dims']} inputs "
                           f"and children {m['children']}; here {d.dims} and {list(d.children)}")
        n = ck.states[d.name]["table"].shape[0]
        theirs = ck.config.module(d.name, d.dims, d.ranges, 0).shape
        if theirs != mc.shape or n != mc.shape.neurons:
            raise MbaError(f"{src}: mismatched checkpoint: module {d.name}'s decoder is "
                           f"{_shape_text(theirs)} there, {_shape_text(mc.shape)} here")
    try:
        agent.load_state(ck.states)
    except (ValueError, TypeError, KeyError) as exc:
        raise MbaError(f"{src}: corrupt checkpoint: {exc}") from None


def _shape_text(p):
    return f"N={p.neurons} n={p.dims} W={p.width} L={p.lanes} F_C={p.centre_frac}"
