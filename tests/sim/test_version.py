"""``mba --version`` prints the installed package's version (``CHANGELOG.md``)."""

import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest

from sim.cli import main


def test_version_is_the_installed_package_metadata(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"mba {version('mba')}\n"


def test_mba_version_from_the_command_line():
    """The installed ``mba`` script (beside the interpreter in the venv) prints it."""
    mba = Path(sys.executable).parent / "mba"
    out = subprocess.run([str(mba), "--version"], capture_output=True, text=True,
                         check=True).stdout
    assert out == "mba 0.2.0\n"
