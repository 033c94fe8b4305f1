"""Writing the commands' files: atomically, and never over a file of the user's.

Atomic writes: a reader never sees a half-written file, and a failed write leaves the
old file as it was (:func:`atomic_write_bytes`, :func:`atomic_write_text`).

The overwrite rule (``docs/inputs.md``): before a command writes anything it checks
every output path with :func:`check_overwrite` (a file) or :func:`check_output_dir`
(a directory of files). A path that does not exist is fine; an existing file is
overwritten only if its content is recognisably what that option writes (an
:class:`OutputKind`: a checkpoint, Amaranth's Verilog, a PNG, ...), or with
``--force``. Anything else is refused with one :class:`~.errors.MbaError` line, before
a single byte is written, so nothing already on disk is lost.
"""

import json
import os
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Callable

from .errors import MbaError

__all__ = ["atomic_write_bytes", "atomic_write_text", "OutputKind", "check_overwrite",
           "check_output_dir", "read_head", "magic_kind", "json_kind", "lines_kind",
           "any_kind", "PNG", "SVG", "PICTURE", "GIF", "VERILOG", "AMARANTH_GENERATED",
           "VCD", "FST", "WAVES", "FORCE_HELP"]

#: The help text of every command's ``--force``.
FORCE_HELP = ("overwrite existing files even if they are not this command's own earlier "
              "output (without it such files are left alone and the command stops)")


def atomic_write_bytes(path, data):
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise MbaError(f"cannot write {path}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise MbaError(f"cannot write {path}: {exc.strerror}") from None
        raise


def _mode_for(path):
    """The permissions of the file being replaced, else the umask's (mkstemp's 0600
    would hide a user's Verilog from their other accounts)."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def atomic_write_text(path, text):
    atomic_write_bytes(path, text.encode("utf-8"))


# ------------------------------------------------------------------ the overwrite rule
@dataclass(frozen=True)
class OutputKind:
    """The kind of file one output option writes, recognised by content.

    ``what`` names it in messages ("an mba checkpoint"); ``test(path)`` says whether
    an existing file is one. A test that fails on the file (unreadable, not parseable)
    means "not this kind".
    """

    what: str
    test: Callable

    def recognises(self, path):
        try:
            return bool(self.test(Path(path)))
        except Exception:  # noqa: BLE001 - any trouble reading or parsing it: not ours
            return False


def _exists(path, option):
    """(exists, is a directory) for ``path``, following symbolic links; a dangling
    link exists (writing would replace it)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return os.path.islink(path), False
    except NotADirectoryError:
        return False, False
    except (OSError, ValueError) as exc:
        raise MbaError(f"{option} {_name(path)}: cannot check the path: "
                       f"{getattr(exc, 'strerror', None) or exc}") from None
    return True, stat.S_ISDIR(st.st_mode)


def _name(path):
    text = str(path)
    return repr(text) if not text.isprintable() else text


def check_overwrite(path, kind, *, force=False, option="--out"):
    """Refuse to overwrite ``path`` unless it is new, of ``kind``, or ``force`` is set.

    A directory where a file is to be written is always an error (``--force`` does not
    remove directories).

    Raises
    ------
    MbaError
        One line naming the option, the path, and what is allowed.
    """
    _check(path, kind, force, option, None)


def _check(path, kind, force, option, directory):
    exists, is_dir = _exists(path, option)
    if is_dir:
        raise MbaError(f"{option} {_name(path)} is a directory; allowed: a file name "
                       f"({kind.what})")
    if not exists or force or kind.recognises(path):
        return
    if directory is None:
        raise MbaError(f"{option} {_name(path)}: refusing to overwrite an existing file that "
                       f"is not {kind.what}; allowed: a new file, {kind.what}, or --force")
    raise MbaError(f"{option} {_name(directory)}: refusing to overwrite {_name(path)}, an "
                   f"existing file that is not {kind.what}; allowed: a new directory, one "
                   f"holding this command's own earlier output, or --force")


def check_output_dir(path, contents, *, force=False, option="--out"):
    """The same rule for an output directory: ``path`` is new or a directory, and each
    file the command will write in it (``contents``: file name or glob pattern ->
    :class:`OutputKind`) is new or of its kind (or ``force``). Other files in it are
    left alone and do not matter.

    A file where the directory should be is always an error (even with ``force``).
    """
    exists, is_dir = _exists(path, option)
    if exists and not is_dir:
        raise MbaError(f"{option} {_name(path)} is a file; allowed: a directory (new, or one "
                       f"this command wrote before)")
    if not exists:
        return
    base = Path(path)
    for name, kind in contents.items():
        targets = sorted(base.glob(name)) if any(c in name for c in "*?[") else [base / name]
        for target in targets:
            _check(target, kind, force, option, path)


# ------------------------------------------------------------------ recognisers
def read_head(path, n=4096):
    """The first ``n`` bytes of a file."""
    with open(path, "rb") as f:
        return f.read(n)


def magic_kind(what, *magics):
    """Files that begin with one of ``magics`` (bytes)."""
    longest = max(len(m) for m in magics)
    return OutputKind(what, lambda p: read_head(p, longest).startswith(tuple(magics)))


def any_kind(what, *kinds):
    """Files of any of ``kinds``."""
    return OutputKind(what, lambda p: any(k.recognises(p) for k in kinds))


#: JSON files larger than this are not read to recognise them.
JSON_LIMIT = 64 << 20


def json_kind(what, test):
    """JSON files whose value passes ``test(value)``."""
    def check(p):
        if p.stat().st_size > JSON_LIMIT:
            return False
        return test(json.loads(p.read_bytes().decode("utf-8")))
    return OutputKind(what, check)


def lines_kind(what, line_ok, *, first=None, limit=1 << 20):
    """UTF-8 text files of at least one line whose lines (those that end in the first
    ``limit`` bytes) all pass ``line_ok(line)``; ``first(line)``, if given, judges the
    first line instead."""
    def check(p):
        with open(p, "rb") as f:
            data = f.read(limit + 1)
        if len(data) > limit:
            data = data[:data.rfind(b"\n", 0, limit) + 1]
        lines = data.decode("utf-8").splitlines()
        if not lines:
            return False
        head = first or line_ok
        return head(lines[0]) and all(line_ok(ln) for ln in lines[1:])
    return OutputKind(what, check)


def _svg(p):
    head = read_head(p, 1 << 16).lstrip()
    return head.startswith((b"<?xml", b"<svg", b"<!DOCTYPE svg", b"<!--")) and b"<svg" in head


PNG = magic_kind("a PNG picture", b"\x89PNG\r\n\x1a\n")
SVG = OutputKind("an SVG picture", _svg)
PICTURE = any_kind("a PNG or SVG picture", PNG, SVG)
GIF = magic_kind("a GIF animation", b"GIF87a", b"GIF89a")
#: Verilog as Amaranth's backend writes it (through Yosys's ``write_verilog``), or a
#: file of an Amaranth build plan.
VERILOG = OutputKind("Verilog written by Amaranth",
                     lambda p: read_head(p, 256).startswith(
                         (b"/* Generated by Yosys ", b"/* Automatically generated by Amaranth")))
#: A file of an Amaranth build plan: each carries Amaranth's "do not edit" banner.
AMARANTH_GENERATED = OutputKind("a file of an Amaranth build plan",
                                lambda p: b"Automatically generated by Amaranth"
                                in read_head(p, 512))
_VCD_KEYWORDS = (b"$comment", b"$date", b"$version", b"$timescale", b"$scope", b"$var",
                 b"$enddefinitions")
VCD = OutputKind("a VCD waveform", lambda p: read_head(p, 4096).lstrip().startswith(
    _VCD_KEYWORDS))
#: An FST file begins with its header block: type 0, then the block's length, 329.
FST = magic_kind("an FST waveform", b"\x00" + (329).to_bytes(8, "big"))
WAVES = any_kind("a VCD or FST waveform", VCD, FST)
