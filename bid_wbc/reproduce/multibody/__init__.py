"""The same scenarios on the paper's point mass and on the multibody biped (biped3d in MuJoCo).

>>> from bid_wbc.reproduce.multibody import compare_multibody
>>> results = compare_multibody("out/multibody", docs_dir="docs")   # ~1-2 minutes
>>> results["scenarios"]["accelerate_1mps"]["runs"]["biped3d"]["td_error_mean_m"]

Four runs per scenario (:data:`RUNS`, described in :mod:`.experiments`): the paper's point mass,
that point mass with the biped's template, the same unprojected, and ``biped3d``.  Every number
is computed from the logs (:mod:`.metrics`: :func:`stance_records`, :func:`measure`), never from
the planner's own predictions.  Writes ``out_dir/*.png`` (:mod:`.figures`),
``out_dir/multibody.md`` (:mod:`.report`) and ``out_dir/multibody.json``; with ``docs_dir`` also
``docs_dir/multibody.md`` with the images copied to ``docs_dir/img/multibody/``
(:mod:`.compare`).

Modules: :mod:`.experiments` (runs, scenarios, options), :mod:`.metrics` (measurements from
logs), :mod:`.figures` (matplotlib), :mod:`.report` (the page's prose and tables),
:mod:`.compare` (the entry point).
"""
from __future__ import annotations

from .compare import compare_multibody
from .experiments import RUNS, SCENARIOS, ScenarioSpec, controllers, run_one
from .metrics import REQUIRED_RUN_KEYS, measure, stance_records, torso_angles

__all__ = ["compare_multibody", "SCENARIOS", "RUNS", "stance_records", "measure",
           "torso_angles", "REQUIRED_RUN_KEYS", "ScenarioSpec", "controllers", "run_one"]
