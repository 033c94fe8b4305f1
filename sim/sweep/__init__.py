"""Sweeps: many runs of the evaluation protocol on a Dask cluster (``mba sweep``).

:mod:`.spec` reads a sweep file into its runs, :mod:`.engine` runs them as Dask tasks
and writes each run's outputs, :mod:`.report` makes the tables and plots
(``docs/sweeps.md``).
"""

from .engine import SweepResult, run_sweep
from .spec import Run, Sweep, Training, load_sweep, parse_sweep

__all__ = ["load_sweep", "parse_sweep", "run_sweep", "Sweep", "Run", "Training",
           "SweepResult"]
