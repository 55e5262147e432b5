"""Plots and a Markdown report of finished sweeps (``bid-wbc sweep-report DIR... --out DOCS``).

Every folder is read and checked before anything is written (:func:`load_sweep_dir`: a
``sweep.json`` of a sweep that completed, a table with its columns, valid cells, one row a
run); a section is named after its folder, with its parents' names when two folders have the
same name (``x/s``, ``y/s``; figures ``x_s_*.png``, ``y_s_*.png``).  For every sweep folder:

* survival maps (PNG heatmaps, one panel per controller side by side): push magnitude x
  direction and magnitude x onset phase, when the sweep varies those axes; a cell is the
  fraction of its runs that did not fall (error rows left out), grid values as they are,
  random samples binned;
* survival-rate curves over every other varied axis (fault levels, speed, ...), one panel per
  controller;
* a table per controller: runs, ok / fell / error, survival rate (ok / (ok + fell)) with its
  95 % Wilson interval, the median recovery steps and worst touch-down error of the survived
  runs, the share of runs that survived and got back to the joystick's speed (within 0.1 m/s
  over two strides; the same measure for every controller, where each controller's
  touch-down error is measured against its own target) and their median steps to it, the
  median peak leg force.

``DOCS/robustness.md`` holds the tables and links the figures in ``DOCS/img/robustness/``.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from .axes import AXES
from .results import OUTCOME_COLUMNS, load_table

MAP_PAIRS = (("push_angle", "push_force"), ("push_phase", "push_force"))
GRID_LIMIT = 16
"""An axis with at most this many distinct values is drawn per value, else binned."""
BINS = {"push_angle": 12, "push_phase": 10}
DEFAULT_BINS = 8


def load_sweep_dir(path: str | Path) -> dict:
    """``{"name", "path", "rows", "info"}`` of a finished sweep folder, checked: a readable
    ``sweep.json`` of a sweep that completed (:func:`check_info`) and its table
    (:func:`~bid_wbc.sweep.results.load_table`: header, cells, run ids) with one row a run of
    that sweep; any fault is one ConfigError."""
    path = Path(path)
    table, meta = path / "results.csv", path / "sweep.json"
    if not table.is_file() or not meta.is_file():
        raise ConfigError("sweep folder", str(path), "needs results.csv and sweep.json (run "
                          "bid-wbc sweep SPEC --out DIR first)")
    info = read_info(meta)
    spec = info["spec"]
    names = ["run_id", "index", "controller", *[a for a in AXES if a in spec["axes"]], "seed",
             *OUTCOME_COLUMNS]
    rows = load_table(table, names)
    _check_rows(rows, info, table)
    return {"name": path.name, "path": path, "rows": rows, "info": info}


def read_info(meta: Path) -> dict:
    """A ``sweep.json``, parsed and checked (:func:`check_info`)."""
    raw = meta.read_bytes()
    try:
        info = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ConfigError("sweep.json", str(meta), f"not readable JSON ({type(exc).__name__}: "
                          f"{exc}); written by bid-wbc sweep?") from None
    check_info(info, str(meta))
    return info


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_count(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


INFO_FIELDS = (
    ("spec", dict, "a table"),
    ("spec.controllers", lambda v: isinstance(v, list) and v and
     all(isinstance(c, str) and c for c in v), "a list of controller names"),
    ("spec.robot", str, "a robot name"),
    ("spec.tracker", str, "a tracker name"),
    ("spec.run", dict, "a table"),
    ("spec.run.settle_steps", _is_count, "a whole number"),
    ("spec.run.max_leg_length", lambda v: v is None or _is_number(v), "a length or null"),
    ("spec.fixed", lambda v: isinstance(v, dict) and all(k in AXES and _is_number(x)
                                                         for k, x in v.items()),
     "a table of axis values"),
    ("spec.axes", lambda v: isinstance(v, dict) and all(k in AXES for k in v),
     "a table of the varied axes"),
    ("spec.sample", dict, "a table"),
    ("spec.sample.mode", lambda v: v in ("grid", "random"), "grid or random"),
    ("spec.sample.count", _is_count, "a whole number"),
    ("spec.sample.seed", _is_count, "a whole number"),
    ("engine", lambda v: isinstance(v, dict) and v.get("engine") in ("local", "dask"),
     "a table naming the engine"),
    ("runs", _is_count, "a whole number"),
    ("ran", _is_count, "a whole number"),
    ("timing", lambda v: isinstance(v, dict) and _is_number(v.get("wall_s", 0)),
     "a table with wall_s"),
)
"""What a report reads of ``sweep.json``: (dotted key, type or test, what is allowed)."""


def check_info(info, source: str) -> None:
    """``info`` (a parsed sweep.json) has what a report reads (:data:`INFO_FIELDS`) and is of
    a sweep that completed."""
    if not isinstance(info, dict):
        raise ConfigError("sweep.json", info, "a table; a sweep.json of bid-wbc sweep is one",
                          source)
    if info.get("complete", "counts" in info) is not True:
        raise ConfigError("sweep.json complete", info.get("complete"), "the sweep did not "
                          "finish (interrupted?): rerun its bid-wbc sweep command to complete it",
                          source)
    for key, test, allowed in INFO_FIELDS:
        value = info
        for part in key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        ok = isinstance(value, test) if isinstance(test, type) else bool(test(value))
        if not ok:
            raise ConfigError(f"sweep.json {key}", value,
                              f"{allowed}; a sweep.json of bid-wbc sweep has it", source)


def _check_rows(rows: list[dict], info: dict, table: Path) -> None:
    """The table holds one row a run of the sweep (``info["runs"]``), of its controllers."""
    labels = {Path(c).stem if c.endswith(".toml") else c for c in info["spec"]["controllers"]}
    for row in rows:
        if row["controller"] not in labels:
            raise ConfigError("controller", row["controller"], f"not one of the sweep's "
                              f"({', '.join(sorted(labels))})", str(table))
    if len(rows) != info["runs"]:
        raise ConfigError("results.csv", str(table), f"holds {len(rows)} rows; its sweep.json "
                          f"says the sweep has {info['runs']} runs (one row a run)")


def section_names(paths: list[Path]) -> list[str]:
    """Distinct section names of sweep folders: each folder's name, with as many of its parent
    folders' names as it takes to tell folders of the same name apart (``x/s``, ``y/s``).
    A folder given twice is a ConfigError."""
    resolved = [Path(p).resolve() for p in paths]
    for i, path in enumerate(resolved):
        if path in resolved[:i]:
            raise ConfigError("DIR", str(paths[i]), "given twice")
    parts = [p.parts[1:] or (p.name,) for p in resolved]
    for depth in range(1, max(len(x) for x in parts) + 1):
        names = ["/".join(x[-depth:]) for x in parts]
        if len(set(names)) == len(names) and len(set(map(file_stem, names))) == len(names):
            return names
    return [f"{name}_{i}" for i, name in enumerate(names)]  # pragma: no cover - odd names


def file_stem(name: str) -> str:
    """The file-name form of a section name (``x/s`` -> ``x_s``)."""
    return name.replace("/", "_")


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a rate k / n."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def controllers_of(rows: list[dict]) -> list[str]:
    return list(dict.fromkeys(r["controller"] for r in rows))


def summary_table(rows: list[dict]) -> list[dict]:
    """One record per controller (see the module docstring)."""
    out = []
    for name in controllers_of(rows):
        mine = [r for r in rows if r["controller"] == name]
        ok = [r for r in mine if r["status"] == "ok"]
        fell = sum(1 for r in mine if r["status"] == "fell")
        error = sum(1 for r in mine if r["status"] == "error")
        n = len(ok) + fell
        rec = [r["recovery_steps"] for r in ok if r["recovery_steps"] is not None]
        speed_rec = [r["speed_recovery_steps"] for r in ok
                     if r.get("speed_recovery_steps") is not None]
        tde = [r["td_error_max"] for r in ok if r["td_error_max"] is not None]
        force = [r["peak_leg_force"] for r in mine if r["peak_leg_force"] is not None]
        out.append({"controller": name, "runs": len(mine), "ok": len(ok), "fell": fell,
                    "error": error, "survival": len(ok) / n if n else math.nan,
                    "interval": wilson(len(ok), n),
                    "not_recovered": len(ok) - len(rec),
                    "median_recovery_steps": float(np.median(rec)) if rec else math.nan,
                    "speed_recovered": len(speed_rec) / n if n else math.nan,
                    "median_speed_recovery_steps": float(np.median(speed_rec)) if speed_rec
                    else math.nan,
                    "median_td_error_max": float(np.median(tde)) if tde else math.nan,
                    "median_peak_leg_force": float(np.median(force)) if force else math.nan})
    return out


def _edges(values: np.ndarray, name: str) -> tuple[np.ndarray, list[str]]:
    """Bin edges and labels of an axis: one bin per distinct value (few), else equal bins."""
    distinct = np.unique(values)
    if len(distinct) <= GRID_LIMIT:
        mids = (distinct[1:] + distinct[:-1]) / 2
        edges = np.concatenate(([-np.inf], mids, [np.inf]))
        return edges, [_num(v) for v in distinct]
    lo, hi = float(values.min()), float(values.max())
    if name == "push_angle":
        lo, hi = 0.0, 360.0
    elif name == "push_phase":
        lo, hi = min(lo, 0.0), max(hi, 1.0)
    count = BINS.get(name, DEFAULT_BINS)
    edges = np.linspace(lo, hi, count + 1)
    edges[-1] = np.nextafter(edges[-1], np.inf)
    labels = [_num((a + b) / 2) for a, b in zip(edges[:-1], edges[1:])]
    return edges, labels


def _num(value: float) -> str:
    """A tick label: whole numbers from 100 up, else 3 significant digits."""
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"


def _values(rows, name) -> np.ndarray:
    values = np.array([r[name] for r in rows], dtype=float)
    return np.mod(values, 360.0) if name == "push_angle" else values


def survival_grid(rows: list[dict], x: str, y: str, all_rows: list[dict]):
    """Survival rate (ny, nx) and run counts over the bins of axes ``x`` and ``y``."""
    xe, xl = _edges(_values(all_rows, x), x)
    ye, yl = _edges(_values(all_rows, y), y)
    rate = np.full((len(yl), len(xl)), np.nan)
    count = np.zeros((len(yl), len(xl)), dtype=int)
    used = [r for r in rows if r["status"] in ("ok", "fell")]
    if used:
        xi = np.digitize(_values(used, x), xe) - 1
        yi = np.digitize(_values(used, y), ye) - 1
        ok = np.array([r["status"] == "ok" for r in used])
        for j in range(len(yl)):
            for i in range(len(xl)):
                cell = (xi == i) & (yi == j)
                count[j, i] = int(cell.sum())
                if count[j, i]:
                    rate[j, i] = ok[cell].mean()
    return rate, count, xl, yl


def _label(name: str) -> str:
    info = AXES[name]
    return f"{name} [{info.unit}]"


def reference_force(spec: dict) -> float | None:
    """The push force [N] of the sweep file's ``[reference]`` impulse over its fixed push
    duration, or None."""
    reference = spec.get("reference") or {}
    duration = spec["fixed"].get("push_duration", AXES["push_duration"].default)
    if not reference or "push_duration" in spec["axes"] or not duration:
        return None
    return reference["push_impulse"] / duration


def _tick_position(value: float, labels: list[str]) -> float:
    """Where ``value`` falls between the heatmap's ticks (labels are the bins' values)."""
    centres = np.array([float(label) for label in labels])
    return float(np.interp(value, centres, np.arange(len(centres)),
                           left=-0.5, right=len(centres) - 0.5))


def plot_map(sweep: dict, x: str, y: str, out: Path) -> Path:
    """Survival heatmap of ``y`` over ``x``, one panel per controller (with the sweep file's
    ``[reference]`` push as a dashed line where ``y`` is the push force)."""
    from ..reproduce.common import save_figure, setup_matplotlib

    plt = setup_matplotlib()
    rows = sweep["rows"]
    names = controllers_of(rows)
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names) + 0.8, 3.6), squeeze=False)
    image = None
    for ax, name in zip(axes[0], names):
        rate, count, xl, yl = survival_grid([r for r in rows if r["controller"] == name], x, y,
                                            rows)
        image = ax.imshow(rate, origin="lower", aspect="auto", cmap="RdYlGn", vmin=0, vmax=1)
        ax.set_xticks(range(len(xl)), xl, rotation=90 if len(xl) > 8 else 0)
        ax.set_yticks(range(len(yl)), yl)
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        ax.grid(False)
        ax.set_title(f"{name}: survived {np.nansum(rate * count) / max(count.sum(), 1):.0%}")
        force = reference_force(sweep["info"]["spec"]) if y == "push_force" else None
        if force is not None:
            ax.axhline(_tick_position(force, yl), color="k", linestyle="--", linewidth=1.2)
            ax.text(len(xl) - 0.5, _tick_position(force, yl),
                    sweep["info"]["spec"]["reference"]["label"], ha="right", va="bottom",
                    fontsize=6)
        if rate.size <= 200:
            for j in range(rate.shape[0]):
                for i in range(rate.shape[1]):
                    if count[j, i]:
                        ax.text(i, j, f"{rate[j, i]:.0%}" if count[j, i] > 1 else
                                ("ok" if rate[j, i] else "fell"), ha="center", va="center",
                                fontsize=6)
    fig.colorbar(image, ax=list(axes[0]), label="survival rate")
    return save_figure(fig, out, f"{file_stem(sweep['name'])}_{y}_{x}.png")


def plot_curves(sweep: dict, names_axes: list[str], out: Path) -> Path:
    """Survival rate over each axis (rows) for each controller (columns)."""
    from ..reproduce.common import save_figure, setup_matplotlib

    plt = setup_matplotlib()
    rows = sweep["rows"]
    names = controllers_of(rows)
    fig, axes = plt.subplots(len(names_axes), len(names), squeeze=False,
                             figsize=(3.8 * len(names), 2.6 * len(names_axes)))
    for r, axis in enumerate(names_axes):
        edges, labels = _edges(_values(rows, axis), axis)
        for c, name in enumerate(names):
            ax = axes[r][c]
            used = [row for row in rows if row["controller"] == name
                    and row["status"] in ("ok", "fell")]
            idx = np.digitize(_values(used, axis), edges) - 1 if used else np.zeros(0, int)
            ok = np.array([row["status"] == "ok" for row in used])
            rate = [ok[idx == i].mean() if np.any(idx == i) else np.nan for i in range(len(labels))]
            ax.plot(range(len(labels)), rate, "o-")
            ax.set_xticks(range(len(labels)), labels, rotation=45 if len(labels) > 6 else 0)
            ax.set_ylim(-0.05, 1.05)
            ax.set_xlabel(_label(axis))
            ax.set_ylabel("survival rate")
            ax.set_title(name)
    fig.tight_layout()
    return save_figure(fig, out, f"{file_stem(sweep['name'])}_curves.png")


def engine_text(engine: dict) -> str:
    """``local pool, 2 workers`` / ``Dask, 2 local workers`` / ``Dask at tcp://...``."""
    if engine.get("engine") == "local":
        return f"local pool, {engine.get('workers')} worker(s)"
    if "scheduler" in engine:
        return f"Dask at {engine['scheduler']}"
    return f"Dask, {engine.get('local_workers')} local worker(s)"


def _fmt(value, spec: str) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else format(value, spec)


def sweep_section(sweep: dict, img_dir: Path, docs_dir: Path) -> list[str]:
    """The Markdown of one sweep (and its figures, written into ``img_dir``)."""
    info, rows = sweep["info"], sweep["rows"]
    spec = info["spec"]
    varied = [name for name in AXES if name in spec["axes"]]
    lines = [f"## {sweep['name']}", ""]
    if spec.get("description"):
        lines += [spec["description"], ""]
    sample = spec["sample"]
    how = (f"{sample['count']:,} seeded random samples (seed {sample['seed']})"
           if sample["mode"] == "random" else "a grid")
    timing = info.get("timing", {})
    lines += [f"{len(rows):,} runs: {how} over {', '.join(varied) or 'no axis'}; robot "
              f"`{spec['robot']}`, tracker `{spec['tracker']}`, fixed "
              + (", ".join(f"{k} = {v:g}" + (f" {AXES[k].unit}" if AXES[k].unit not in ("", "1")
                                                else "") for k, v in spec["fixed"].items())
                 or "nothing")
              + f"; push onset counted from touch-down {spec['run']['settle_steps']} of the "
              f"unperturbed run; leg-length limit "
              + (f"{spec['run']['max_leg_length']:g} m" if spec['run']['max_leg_length'] else "none")
              + f". Sweep file `{spec.get('source') or '?'}`; {engine_text(info['engine'])}, "
              f"{timing.get('wall_s', 0):.0f} s wall for the {info.get('ran', 0)} runs of its "
              "last invocation.", ""]
    force = reference_force(spec)
    if force is not None:
        lines += [f"Reference (the dashed line on the maps): {spec['reference']['label']} "
                  f"({spec['reference']['push_impulse']:g} N s, {force:g} N over the sweep's "
                  f"{spec['reference']['push_impulse'] / force:g} s pushes).", ""]
    lines += ["| controller | runs | ok | fell | error | survival rate (95 % CI) | "
              "median recovery steps | median worst TD error [m] | speed recovered | "
              "median speed-recovery steps | median peak leg force [N] |",
              "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|"]
    for rec in summary_table(rows):
        lo, hi = rec["interval"]
        lines.append(f"| {rec['controller']} | {rec['runs']} | {rec['ok']} | {rec['fell']} | "
                     f"{rec['error']} | {_fmt(rec['survival'], '.1%')} ({_fmt(lo, '.1%')}-"
                     f"{_fmt(hi, '.1%')}) | {_fmt(rec['median_recovery_steps'], 'g')} | "
                     f"{_fmt(rec['median_td_error_max'], '.3f')} | "
                     f"{_fmt(rec['speed_recovered'], '.1%')} | "
                     f"{_fmt(rec['median_speed_recovery_steps'], 'g')} | "
                     f"{_fmt(rec['median_peak_leg_force'], '.0f')} |")
    errors = [r for r in rows if r["status"] == "error"]
    if errors:
        reasons = {}
        for r in errors:
            reasons.setdefault(r["reason"].split(" (")[0][:120], 0)
            reasons[r["reason"].split(" (")[0][:120]] += 1
        lines += ["", "Error rows (not in the survival rates): "
                  + "; ".join(f"{n} x {why}" for why, n in sorted(reasons.items()))]
    lines.append("")
    figures = []
    if any(x in varied and y in varied for x, y in MAP_PAIRS) or \
            any(a not in ("push_angle", "push_phase") for a in varied):
        img_dir.mkdir(parents=True, exist_ok=True)
    for x, y in MAP_PAIRS:
        if x in varied and y in varied:
            figures.append(plot_map(sweep, x, y, img_dir))
    others = [a for a in varied if a not in ("push_angle", "push_phase")]
    if others:
        figures.append(plot_curves(sweep, others, img_dir))
    for path in figures:
        rel = path.relative_to(docs_dir) if docs_dir in path.parents else path
        lines += [f"![{path.stem}]({rel.as_posix()})", ""]
    return lines


def sweep_command(sweep: dict) -> str:
    """The ``bid-wbc sweep`` command that wrote a sweep folder (its file, its folder, the
    controllers run when only some of the file's)."""
    info = sweep["info"]
    spec = info["spec"]
    present = controllers_of(sweep["rows"])
    labels = [Path(c).stem if c.endswith(".toml") else c for c in spec["controllers"]]
    only = "" if set(labels) <= set(present) else \
        "".join(f" --controller {name}" for name in present)
    return f"bid-wbc sweep {spec.get('source') or 'SPEC.toml'} --out {sweep['path']}{only}"


def write_report(sweep_dirs: list[str | Path], docs_dir: str | Path,
                 command: str | None = None) -> Path:
    """Write ``docs_dir/robustness.md`` and its figures; return the Markdown path."""
    docs_dir = Path(docs_dir).resolve()
    names = section_names([Path(d) for d in sweep_dirs])
    sweeps = [{**load_sweep_dir(d), "name": name} for d, name in zip(sweep_dirs, names)]
    img_dir = docs_dir / "img" / "robustness"
    docs_dir.mkdir(parents=True, exist_ok=True)
    lines = ["# Robustness sweeps", "",
             "Generated by `bid-wbc sweep-report` from the tables of `bid-wbc sweep` (see "
             "[sweeps.md](sweeps.md)). Survival rate = runs that did not fall / runs "
             "that ran (error rows, e.g. a run the loop refuses, are counted apart). "
             "Recovery steps: touch-downs after the push onset that missed the template's "
             "touch-down target by 1 cm or more before every later one stayed within 1 cm "
             "(survived runs that recovered). Worst TD error: the largest "
             "|CoM at touch-down - com_td_target| after the push, against each controller's "
             "own target (BID: the touch-down its last stance planned; a baseline: what it "
             "predicts), so it compares a controller with itself. Speed recovered: runs that "
             "survived and whose last two-stride windows all had the CoM's mean velocity within "
             "0.1 m/s of the joystick's (share of the runs that ran), with the median steps "
             "to get there. Read the two controllers' rates with what each regulates: BID "
             "steers the CoM back onto the joystick's path (after a push it runs faster or "
             "slower than the command until it is back on the path, which the speed measure "
             "counts as not recovered), the Raibert baseline regulates the velocity only and "
             "leaves the path; its leg is never longer than its rest length, so the "
             "leg-length limit that ends many BID runs cannot end a Raibert run.", ""]
    if command:
        runs = [sweep_command(sweep) for sweep in sweeps]
        lines += ["Regenerate (the sweeps, then this page):", "", "```bash", *runs, command,
                  "```", ""]
    for sweep in sweeps:
        lines += sweep_section(sweep, img_dir, docs_dir)
    path = docs_dir / "robustness.md"
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return path
