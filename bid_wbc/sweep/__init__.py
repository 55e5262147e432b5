"""Robustness at scale: run a controller (or several) over a grid or a seeded random sample of
pushes, commands and faults, on a local process pool or Dask, into one table.

* :mod:`~bid_wbc.sweep.spec`: the sweep file (TOML) and its runs;
* :mod:`~bid_wbc.sweep.axes`: what can vary, units, grid and random sampling;
* :mod:`~bid_wbc.sweep.checks`: what would fail every run, refused before anything is written;
* :mod:`~bid_wbc.sweep.runner`: one run (push onset, run length, errors as rows);
* :mod:`~bid_wbc.sweep.metrics`: what is recorded of a run;
* :mod:`~bid_wbc.sweep.engines`: local process pool and Dask distributed;
* :mod:`~bid_wbc.sweep.results`: ``results.csv``; :mod:`~bid_wbc.sweep.driver`: resume, sweep.json;
* :mod:`~bid_wbc.sweep.report`: survival maps, survival-rate curves and ``robustness.md``.
"""
from .driver import SweepResult, run_sweep
from .engines import DaskEngine, LocalEngine
from .spec import SweepSpec, load_sweep, sweep_from_dict

__all__ = ["DaskEngine", "LocalEngine", "SweepResult", "SweepSpec", "load_sweep", "run_sweep",
           "sweep_from_dict"]
