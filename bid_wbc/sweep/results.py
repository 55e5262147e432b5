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

A table is read back checked (:func:`read_records`; a rerun: :func:`read_rows`, a report:
:func:`load_table`): UTF-8, the header of its sweep, every cell what a sweep writes (numbers
where they belong, axis values in their ranges, a status of :data:`STATUSES`), run ids
``<index>-<controller>`` of their row, each once.  A fault is one ConfigError.
"""
from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

from ..errors import ConfigError
from .axes import AXES, check_value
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


INTEGER_COLUMNS = ("index", "seed", "recovery_steps", "speed_recovery_steps", "touchdowns")
"""Columns of whole numbers >= 0 (empty: undefined, except ``index`` and ``seed``)."""
TEXT_COLUMNS = ("run_id", "controller", "status", "reason")


def parse_cell(name: str, text: str, line: int, source: str):
    """The value of one cell of column ``name`` (text as it is, a number parsed, empty None);
    a cell the sweep cannot have written is a ConfigError naming the column and the line."""
    if name == "reason":
        return text
    if name == "status":
        if text not in STATUSES:
            raise ConfigError("status", text, f"line {line}: one of {', '.join(STATUSES)}", source)
        return text
    if name in ("run_id", "controller"):
        if not text:
            raise ConfigError(name, text, f"line {line}: a non-empty name", source)
        return text
    required = name in ("index", "seed") or name in AXES
    if text == "" and not required:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ConfigError(name, text, f"line {line}: a finite number", source)
    if name in AXES:
        try:
            return check_value(name, value, name, source)
        except ConfigError as exc:
            raise ConfigError(name, text, f"line {line}: {exc.allowed}", source) from None
    if name in INTEGER_COLUMNS:
        if not (value.is_integer() and value >= 0):
            raise ConfigError(name, text, f"line {line}: a whole number >= 0", source)
        return int(value)
    return value


def _text(path: Path, keep_cut_line: bool) -> str:
    """A table's text: UTF-8, with a header line; a last line without its newline (a row cut
    off by an interrupted sweep) left out unless ``keep_cut_line``."""
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError("results.csv", str(path), f"not UTF-8 text (byte {raw[exc.start]:#04x} "
                          f"at offset {exc.start}); written by bid-wbc sweep?") from None
    if not keep_cut_line and not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]
    if not text.strip():
        raise ConfigError("results.csv", str(path), "is empty (no header line): not a table "
                          "of bid-wbc sweep")
    return text


def _check_header(header: list[str], names: list[str], source: str) -> None:
    """The header is exactly ``names``; else a ConfigError saying the first difference."""
    if header == names:
        return
    extra = [n for n in header if n not in names]
    missing = [n for n in names if n not in header]
    if extra:
        what = f"column {extra[0]!r} is not one of this sweep's"
    elif missing:
        what = f"column {missing[0]!r} is missing"
    else:
        what = "the columns are out of order or repeated"
    raise ConfigError("header", ",".join(header), f"{what}; the columns are "
                      f"{','.join(names)}", source)


def read_records(path: Path, names: list[str], keep_cut_line: bool = False) -> list[dict]:
    """The rows of a results.csv whose header is ``names``, values parsed
    (:func:`parse_cell`), each with its ``line``; every row checked: its cell count, its
    cells, its run id (``<index>-<controller>``) and no run id twice.  Any fault is one
    ConfigError naming the column (or ``header``, ``run_id``) and the line.  A last line
    without its newline (cut off by an interrupted sweep) is left out unless
    ``keep_cut_line`` (then it is checked as a row)."""
    source = str(path)
    reader = csv.reader(io.StringIO(_text(path, keep_cut_line), newline=""))
    try:
        header = next(reader)
        _check_header(header, names, source)
        rows, lines = [], {}
        for record in reader:
            line = reader.line_num
            if len(record) != len(names):
                raise ConfigError("row", ",".join(record)[:80], f"line {line}: {len(record)} "
                                  f"cells, the header has {len(names)}", source)
            row = {n: parse_cell(n, t, line, source) for n, t in zip(names, record)}
            _check_run_id(row, line, source)
            if row["run_id"] in lines:
                raise ConfigError("run_id", row["run_id"], f"line {line}: also on line "
                                  f"{lines[row['run_id']]} (a run is one row)", source)
            lines[row["run_id"]] = line
            rows.append({**row, "line": line})
    except csv.Error as exc:
        raise ConfigError("results.csv", source, f"line {reader.line_num}: not CSV "
                          f"({exc})") from None
    return rows


def _check_run_id(row: dict, line: int, source: str) -> None:
    """``run_id`` is ``<index, 5 digits or more>-<controller>``."""
    number, _, label = row["run_id"].partition("-")
    if not (number.isdigit() and len(number) >= 5 and int(number) == row["index"]
            and label == row["controller"]):
        raise ConfigError("run_id", row["run_id"], f"line {line}: <index>-<controller> of its "
                          f"row, {row['index']:05d}-{row['controller']}", source)


def read_rows(path: Path, spec: SweepSpec, tasks: list[RunTask]) -> dict[str, dict[str, str]]:
    """Rows (text cells) of an existing table of this sweep by run id, checked
    (:func:`read_records`, the header of ``columns(spec)``) and each the row of its task in
    ``tasks`` (every run of the spec: its index, controller, axis values and seed); a cut-off
    last line (an interrupted sweep) is left out (it runs again)."""
    names = columns(spec)
    by_id = {task.run_id: task for task in tasks}
    rows = {}
    for record in read_records(path, names):
        task = by_id.get(record["run_id"])
        if task is None:
            raise ConfigError("run_id", record["run_id"], f"line {record['line']}: not a run "
                              "of this sweep", str(path))
        planned = make_row(spec, task, {})
        for name in ("index", "controller", *spec.axis_names, "seed"):
            if cell(record[name]) != planned[name]:
                raise ConfigError(name, cell(record[name]), f"line {record['line']}: run "
                                  f"{task.run_id} of this sweep has {planned[name]}", str(path))
        rows[task.run_id] = {n: cell(record[n]) for n in names}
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


def load_table(path: str | Path, names: list[str]) -> list[dict]:
    """A finished results.csv with the header ``names``, checked (:func:`read_records`), as
    dicts with numbers parsed (empty -> None), for reports."""
    records = read_records(Path(path), names, keep_cut_line=True)
    return [{k: v for k, v in r.items() if k != "line"} for r in records]
