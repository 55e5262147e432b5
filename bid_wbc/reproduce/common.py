"""Shared pieces of the reproduction: settings (full / quick), progress display, metric records,
closed-loop runs and figure style.

Every paper-versus-ours number is a :func:`metric` record ``{"ours", "paper", "unit", "figure",
"definition", "note"}``; each figure module returns a :class:`Section` of such records, extra
numbers (``details``) and the PNG files it wrote.
"""
from __future__ import annotations

import math
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterator, TextIO

import numpy as np

from ..config import ControllerConfig, load_controller
from ..run import RunOptions, RunResult, simulate
from ..scenario import JoystickSchedule, Scenario
from ..sim import ForceWindow

PIPELINE = "projection"
"""Tracker of the paper's figures: the point-foot projection (29), as in the paper (Sec. IV)."""

# paper colours of Fig. 9 and a fixed palette for the rest
STANCE_QUIET, STANCE_PUSHED, FLIGHT = "tab:green", "tab:red", "tab:blue"
AXIS_COLORS = {"x": "tab:blue", "y": "tab:orange", "z": "tab:green"}


@dataclass(frozen=True)
class Settings:
    """What a reproduction run does; :meth:`full` is the documented run, :meth:`quick` the test.

    Times [s], forces [N], speeds [m/s].
    """

    quick: bool = False
    fig7_duration: float | None = None  # None: the scenario's own duration
    fig8_duration: float | None = None
    fig9_duration: float = 12.0
    fig9_push: tuple[float, float] = (4.0, 8.0)
    fig9_speed: float = 1.0
    fig9_force: float = 50.0
    limit_speed: float = 1.0  # the Fig. 9 setting
    limit_duration: float = 12.0
    limit_push: tuple[float, float] = (4.0, 8.0)
    down_bracket: tuple[float, float] = (500.0, 1500.0)
    down_tol: float = 1.0
    down_speeds: tuple[float, ...] = (0.0, 2.0, 3.0)  # extra speeds of the downward limit
    down_speed_tol: float = 5.0
    down_replan_bracket: tuple[float, float] = (500.0, 3000.0)  # with template.replan_stance
    lateral_bound: float = 100_000.0
    lateral_paper: float = 10_000.0
    lateral_tol: float = 100.0
    onset_scan: int = 9  # push onsets spread over one step for the 10 kN leg length (0: none)
    leg_limit: float = 1.5  # [m] leg-length limit of the "realistic leg" variant
    leg_limit_bracket: tuple[float, float] = (0.0, 2000.0)
    leg_limit_tol: float = 5.0
    figure_speeds: tuple[float, ...] = tuple(float(v) for v in range(16))
    threshold_speeds: tuple[float, ...] = tuple(float(v) for v in range(16, 31))
    threshold_refine: float = 0.1  # [m/s] bisection resolution of the threshold speed (0: none)
    speed_duration: float = 3.0
    force_tolerance: float = 0.01  # "unchanged" = within 1 % of the 0 m/s peak
    fig12_duration: float = 6.0
    fig12_speed: float = 2.0
    bench_repeats: int = 3
    bench_duration: float | None = None  # None: the default 12 s scenario
    qp_crosscheck: bool = True

    @classmethod
    def full(cls) -> "Settings":
        return cls()

    @classmethod
    def quick_settings(cls) -> "Settings":
        """Short runs, few speeds, coarse bisections (for the test suite)."""
        return cls(quick=True, fig7_duration=4.0, fig8_duration=4.0, fig9_duration=6.0,
                   fig9_push=(2.0, 4.0), limit_duration=6.0, limit_push=(1.0, 5.0),
                   down_bracket=(500.0, 1100.0), down_tol=40.0, down_speeds=(),
                   down_replan_bracket=(500.0, 3000.0),
                   lateral_tol=25_000.0, onset_scan=0, leg_limit_bracket=(0.0, 800.0), leg_limit_tol=100.0,
                   figure_speeds=(0.0, 5.0, 10.0, 15.0), threshold_speeds=(20.0, 25.0),
                   threshold_refine=0.0, speed_duration=2.0, fig12_duration=3.0,
                   bench_repeats=1, bench_duration=1.0, qp_crosscheck=False)


def metric(ours: Any, paper: Any, unit: str, figure: str, definition: str, note: str = "",
           reference: Any = None, at_least: bool = False, paper_survived: bool = False,
           higher_is_fine: bool = False) -> dict:
    """One row of the table: our value beside the paper's (None where the paper gives none).

    ``reference``: the value an independent implementation measured, where one is known;
    ``at_least``: ours is a lower bound (the search's upper end passed); ``paper_survived``: the
    paper's value is a force it survived, not a limit (so any ours >= paper agrees);
    ``higher_is_fine``: a rate where exceeding the paper's value is no disagreement.
    """
    record = {"ours": plain(ours), "paper": plain(paper), "unit": unit, "figure": figure,
              "definition": definition, "note": note}
    if reference is not None:
        record["reference"] = plain(reference)
    if at_least:
        record["at_least"] = True
    if paper_survived:
        record["paper_survived"] = True
    if higher_is_fine:
        record["higher_is_fine"] = True
    return record


def plain(value: Any) -> Any:
    """numpy scalars and arrays -> JSON-ready Python values (non-finite floats -> None)."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None  # strict JSON: NaN -> null
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


@dataclass
class Section:
    """What one figure or concern produced: metric records, extra numbers, PNG paths."""

    metrics: dict[str, dict] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)
    figures: list[Path] = field(default_factory=list)
    artifacts: dict[str, Any] = field(default_factory=dict)  # in-memory only (logs), not written


class Progress:
    """Compact progress lines on stderr: ``[3/17] fig9 force y ... 1.2 s``."""

    def __init__(self, total: int, enabled: bool = True, stream: TextIO | None = None):
        self.total = total
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.count = 0
        self.started = time.perf_counter()

    @contextmanager
    def task(self, label: str) -> Iterator[None]:
        self.count += 1
        if self.enabled:
            self.stream.write(f"[{self.count}/{self.total}] {label} ... ")
            self.stream.flush()
        start = time.perf_counter()
        try:
            yield
        except BaseException:
            if self.enabled:
                self.stream.write("failed\n")
                self.stream.flush()
            raise
        if self.enabled:
            self.stream.write(f"{time.perf_counter() - start:.1f} s\n")
            self.stream.flush()

    def elapsed(self) -> float:
        return time.perf_counter() - self.started


def step(progress: Progress | None, label: str, work):
    """Run ``work()`` as one progress task (or silently without a progress display)."""
    if progress is None:
        return work()
    with progress.task(label):
        return work()


def paper_controller(sway_offset: float | None = None,
                     replan_stance: bool = False) -> ControllerConfig:
    """The paper's controller, optionally with another sway offset Delta x_com,TD [m] and with
    stance replanning (``template.replan_stance``, off in the paper)."""
    cfg = load_controller("paper")
    if sway_offset is None and not replan_stance:
        return cfg
    changes = {"replan_stance": True} if replan_stance else {}
    if sway_offset is not None:
        changes["sway_offset"] = float(sway_offset)
    return replace(cfg, template=replace(cfg.template, **changes))


def constant_run(speed: float, duration: float, push: tuple[float, float, float] | None = None,
                 window: tuple[float, float] = (4.0, 8.0), tracker: str = PIPELINE,
                 controller: ControllerConfig | None = None, start_speed: float = 0.0,
                 max_leg_length: float | None = None) -> RunResult:
    """A run at a constant forward joystick speed [m/s] with an optional constant force [N] over
    ``window`` [s]; the robot starts at the apex height with forward speed ``start_speed``."""
    pushes = (ForceWindow(tuple(float(f) for f in push), *window),) if push is not None else ()
    scenario = Scenario(duration=duration, joystick=JoystickSchedule.constant(speed, 0.0, 0.0),
                        pushes=pushes, com_vel=(start_speed, 0.0, 0.0), name="reproduce")
    return simulate(controller or paper_controller(), scenario,
                    RunOptions(tracker=tracker, max_leg_length=max_leg_length))


def finite(value: float) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def agreement(ours: float, paper: float, rel: float = 0.1) -> str:
    """'matches' within ``rel`` of the paper's value, else 'differs from' with the ratio."""
    if not (finite(ours) and finite(paper)) or paper == 0:
        return "cannot be compared with"
    ratio = ours / paper
    if abs(ratio - 1.0) <= rel:
        return f"matches (within {rel * 100:.0f} %)"
    return f"differs from ({ratio:.2f} x)"


def setup_matplotlib():
    """pyplot on the Agg backend with a readable default style."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "figure.dpi": 110, "savefig.dpi": 110, "font.size": 9, "axes.titlesize": 10,
        "axes.labelsize": 9, "legend.fontsize": 8, "axes.grid": True, "grid.alpha": 0.3,
        "lines.linewidth": 1.2,
    })
    return plt


def save_figure(fig, out_dir: Path, name: str) -> Path:
    """Write ``out_dir/name`` and close the figure."""
    path = Path(out_dir) / name
    fig.savefig(path, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
