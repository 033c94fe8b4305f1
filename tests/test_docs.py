"""The documentation stays reference, and its references resolve.

- No page of ``docs/``, the README or the changelog names a numbered stage of the work
  ("session 3", "issue 17", ...): those numbers mean nothing to a user; the history is
  ``CHANGELOG.md``, by version.
- Nothing in the repository points at reading notes outside it: the paper's reading is
  ``docs/paper.md``, the learning pitfalls are in ``docs/firmware.md``.
- Every path of a page under docs/ named anywhere in the code or the docs is a file that
  exists (and, with an anchor after '#', a heading it has).
- The site builds with ``mkdocs build --strict`` (``mkdocs.yml``): a broken link between
  pages, a missing anchor or an API reference that does not resolve fails it.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The pages a user reads: every page of docs/, the README and the changelog.
PAGES = sorted(ROOT.glob("docs/**/*.md")) + [ROOT / "README.md", ROOT / "CHANGELOG.md"]

#: Where code and docs live (what a reference to docs/ may appear in).
SOURCE_DIRS = ("hdl", "firmware", "sim", "tests", "cocotb_tests", "bench", "docs", "configs",
               "examples", "sweeps")
SOURCE_SUFFIXES = {".py", ".md", ".toml", ".yml", ".yaml", ".txt", ".cfg", ""}

#: A numbered stage of the work, in any of its names.
STAGE_WORDS = re.compile(
    r"\b(?:sessions?|issues?|stages?|stops?)\s+(?:#\s*)?\d+", re.IGNORECASE)

#: The reading notes that are not part of the repository (spelled in two pieces so that
#: this file does not name them).
OUTSIDE_NOTES = re.compile("NOTES" + r"\.md|LEARNING" + "-NOTES")

DOC_REF = re.compile(r"\bdocs/([\w./-]+?\.md)(?:#([\w-]+))?")


def _sources():
    for top in [ROOT / d for d in SOURCE_DIRS]:
        for path in sorted(top.rglob("*")):
            if path.is_file() and path.suffix in SOURCE_SUFFIXES and \
                    "__pycache__" not in path.parts:
                yield path
    for name in ("README.md", "CHANGELOG.md", "Makefile", "pyproject.toml", "mkdocs.yml"):
        if (ROOT / name).exists():
            yield ROOT / name


def _text(path):
    return path.read_text(encoding="utf-8", errors="replace")


def _where(path, text, start):
    name = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
    return f"{name}:{text.count(chr(10), 0, start) + 1}"


def _stage_words(paths):
    found = []
    for path in paths:
        text = _text(path)
        found += [f"{_where(path, text, m.start())}: {m.group(0)!r}"
                  for m in STAGE_WORDS.finditer(text)]
    return found


def test_no_page_names_a_numbered_stage_of_the_work():
    found = _stage_words(PAGES)
    assert not found, "pages that tell the history by stages of the work:\n" + "\n".join(found)


def test_the_check_finds_a_stage_of_the_work(tmp_path):
    """The check can fail: a page that says "session 3" (or "issue 17") is found."""
    page = tmp_path / "probe.md"
    page.write_text("# Probe\n\nMeasured in session 3, see issue 17.\n")
    found = [f.split(": ", 1)[1] for f in _stage_words([page])]
    assert found == ["'session 3'", "'issue 17'"]


def test_nothing_points_at_reading_notes_outside_the_repository():
    found = []
    for path in _sources():
        if path == Path(__file__).resolve():
            continue
        text = _text(path)
        found += [f"{_where(path, text, m.start())}: {m.group(0)}"
                  for m in OUTSIDE_NOTES.finditer(text)]
    assert not found, ("references to notes outside the repository (use docs/paper.md or "
                       "docs/firmware.md):\n" + "\n".join(found))


def _slug(heading):
    """The anchor Python-Markdown's toc extension gives a heading (mkdocs's default)."""
    text = re.sub(r"[`*_]|\[([^\]]*)\]\([^)]*\)", r"\1", heading).strip().lower()
    text = re.sub(r"[^\w\s-]", "", text)
    return re.sub(r"[\s]+", "-", text)


def _anchors(page):
    anchors = set()
    in_code = False
    for line in _text(page).splitlines():
        if line.startswith("```"):
            in_code = not in_code
        elif not in_code and (m := re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)):
            anchors.add(_slug(m.group(1)))
    return anchors


def test_every_docs_reference_names_a_page_that_exists():
    missing = []
    for path in _sources():
        text = _text(path)
        for m in DOC_REF.finditer(text):
            target = ROOT / "docs" / m.group(1)
            if not target.is_file():
                missing.append(f"{_where(path, text, m.start())}: docs/{m.group(1)}")
            elif m.group(2) and m.group(2) not in _anchors(target):
                missing.append(f"{_where(path, text, m.start())}: docs/{m.group(1)}"
                               f"#{m.group(2)} (no such heading)")
    assert not missing, "references to docs that do not exist:\n" + "\n".join(missing)


def test_the_site_builds_strictly(tmp_path):
    """``mkdocs build --strict`` of ``mkdocs.yml`` (``make docs`` builds the same into
    ``site/``): every page in the nav, every link and anchor between pages, every
    ``::: module`` of the API reference."""
    pytest.importorskip("mkdocs")
    mkdocs = Path(sys.executable).parent / "mkdocs"
    command = [str(mkdocs)] if mkdocs.exists() else [shutil.which("mkdocs") or "mkdocs"]
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    # Not --quiet: it hides the warnings from the strict count, and the build passes.
    done = subprocess.run(command + ["build", "--strict", "-d", str(tmp_path / "site")],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "site" / "index.html").is_file()
    assert (tmp_path / "site" / "api" / "contract" / "index.html").is_file()


API_ENTRY = re.compile(r"^::: ([\w.]+)\s*$", re.M)


def _modules():
    """Every module of the three packages, by dotted name."""
    for package in ("hdl", "firmware", "sim"):
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.name == "__main__.py":
                continue
            parts = path.relative_to(ROOT).with_suffix("").parts
            yield ".".join(parts[:-1] if path.name == "__init__.py" else parts)


def test_every_module_has_its_api_reference():
    """A module of ``hdl``, ``firmware`` or ``sim`` without a ``::: module`` line in
    ``docs/api/`` would be missing from the site; an entry for a module that is gone
    would fail the build (the test above) only once mkdocstrings is installed."""
    entries = {m.group(1) for page in (ROOT / "docs" / "api").glob("*.md")
               for m in API_ENTRY.finditer(_text(page))}
    modules = set(_modules())
    assert not modules - entries, f"modules without an API page entry: {sorted(modules - entries)}"
    assert not entries - modules, f"API entries of no module: {sorted(entries - modules)}"


CONFLICT_MARK = re.compile(r"^(?:<{7}|>{7}) |^={7}$", re.M)


def test_no_file_keeps_a_merge_conflict_marker():
    """A merge left unresolved in a page or a source file (git's ``<<<<<<<``,
    ``=======`` and ``>>>>>>>`` lines)."""
    found = [_where(path, text, m.start()) for path in sorted(set(_sources()) | set(PAGES))
             for text in [_text(path)] for m in CONFLICT_MARK.finditer(text)]
    assert not found, "merge conflict markers:\n" + "\n".join(found)
