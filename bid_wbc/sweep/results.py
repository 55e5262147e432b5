"""``results.csv``: one row a run, in run-id order, with a fixed column order.

Columns: ``run_id``, ``index`` (the point), ``controller``, the varied axes (canonical order,
:data:`bid_wbc.sweep.axes.AXES`, units there), ``seed`` (fault noise), then
:data:`OUTCOME_COLUMNS`: ``status`` (ok / fell / error), ``reason``, ``fall_time`` [s],
``t_perturb`` [s], ``push_start`` / ``push_end`` [s], ``duration`` [s] (planned),
``sim_time`` [s] (simulated), the metrics of :mod:`bid_wbc.sweep.metrics`
(``td_error_max`` [m], ``recovery_steps``, ``speed_recovery_steps``, ``peak_leg_force`` [N], ``mean_speed`` [m/s],
``touchdowns``).  Floats are written with 12 significant digits (``format(x, ".12g")``), an
undefined value as an empty cell, so a table is the same text whatever engine produced it.
Wall-clock times are not in the table (they go to ``sweep.json``).
"""
from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

from .spec import RunTask, SweepSpec

OUTCOME_COLUMNS = ("status", "reason", "fall_time", "t_perturb", "push_start", "push_end",
                   "duration", "sim_time", "td_error_max", "recovery_steps", "speed_recovery_steps",
                   "peak_leg_force",
                   "mean_speed", "touchdowns")
STATUSES = ("ok", "fell", "error")


def columns(spec: SweepSpec) -> list[str]:
    """The column order of a sweep's table."""
    return ["run_id", "index", "controller", *spec.axis_names, "seed", *OUTCOME_COLUMNS]


def cell(value) -> str:
    """One CSV cell: floats to 12 significant digits, None (undefined) empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return format(value, ".12g") if math.isfinite(value) else ""
    return str(value)


def make_row(spec: SweepSpec, task: RunTask, outcome: dict) -> dict[str, str]:
    """A table row (column -> text) of a task and the outcome its worker returned."""
    from .spec import controller_label

    values = {"run_id": task.run_id, "index": task.index,
              "controller": controller_label(task.controller), "seed": task.seed}
    values.update({name: task.params[name] for name in spec.axis_names})
    values.update({key: outcome.get(key) for key in OUTCOME_COLUMNS})
    reason = values["reason"] or ""
    values["reason"] = " ".join(str(reason).split())  # one line
    return {name: cell(values.get(name)) for name in columns(spec)}


def read_rows(path: Path, spec: SweepSpec) -> dict[str, dict[str, str]]:
    """Rows of an existing table by run id; rows with another column set or a cut-off last
    line (an interrupted sweep) are left out (they run again)."""
    if not path.is_file():
        return {}
    names = columns(spec)
    rows = {}
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        if header != names:
            return {}
        for record in reader:
            if len(record) == len(names) and record[names.index("status")] in STATUSES:
                row = dict(zip(names, record))
                rows[row["run_id"]] = row
    return rows


def row_text(names: list[str], rows) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    for row in rows:
        writer.writerow([row[n] for n in names])
    return buffer.getvalue()


def write_table(path: Path, spec: SweepSpec, rows: dict[str, dict[str, str]]) -> None:
    """Write the whole table sorted by run id, atomically (a temporary file, then rename)."""
    names = columns(spec)
    text = row_text(names, [dict(zip(names, names))]) + \
        row_text(names, [rows[k] for k in sorted(rows)])
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


class Appender:
    """Appends each finished row to the table at once (an interrupted sweep keeps its rows)."""

    def __init__(self, path: Path, spec: SweepSpec):
        self.names = columns(spec)
        self.handle = path.open("a", newline="", encoding="utf-8")

    def add(self, row: dict[str, str]) -> None:
        self.handle.write(row_text(self.names, [row]))
        self.handle.flush()

    def close(self) -> None:
        self.handle.close()


def load_table(path: str | Path) -> list[dict]:
    """A results.csv as a list of dicts with numbers parsed (empty -> None), for reports."""
    out = []
    with Path(path).open(newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            parsed = {}
            for key, text in row.items():
                if key in ("run_id", "controller", "status", "reason"):
                    parsed[key] = text
                elif text == "":
                    parsed[key] = None
                else:
                    try:
                        parsed[key] = float(text)
                    except ValueError:
                        parsed[key] = text
            out.append(parsed)
    return out
