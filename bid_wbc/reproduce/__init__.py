"""Reproduce the paper's simulations (Sec. IV-V): figures and a paper-versus-ours table.

>>> from bid_wbc.reproduce import reproduce
>>> results = reproduce("out/repro")              # full run (a few minutes, see docs/reproduction.md)
>>> results["downward_force_limit_N"]["ours"], results["downward_force_limit_N"]["paper"]

Writes ``out_dir/*.png`` (matplotlib, Agg), ``out_dir/reproduction.md`` and
``out_dir/reproduction.json`` (layout in :mod:`bid_wbc.reproduce.table`).  With ``docs_dir`` it
also writes ``docs_dir/reproduction.md`` with the images copied to ``docs_dir/img/repro/``.
The paper's figures use the projection pipeline (29), as the paper did; Fig. 12 runs without the
projection; the QP pipeline is timed and cross-checked once (Fig. 9, force in y).
"""
from __future__ import annotations

import datetime
from dataclasses import asdict
import os
import platform
import shutil
from pathlib import Path

from . import compute, fig7, fig8, fig9, fig12, limits, speeds
from .common import PIPELINE, Progress, Section, Settings, plain, step
from .table import write_json, write_markdown

__all__ = ["reproduce", "Settings", "REQUIRED_KEYS"]

REQUIRED_KEYS = (
    "lateral_force_survived_N", "lateral_leg_length_max_m", "downward_force_limit_N",
    "downward_force_limit_replan_N",
    "cmp_first_stance_mm", "cmp_steady_mm", "speed_force_unchanged_up_to_mps",
    "limit_cycle_distance_mm", "loop_ticks_per_s", "loop_qp_ticks_per_s",
)
"""Metrics every ``reproduction.json`` holds (each ``{"ours", "paper", "unit", ...}``)."""

DOCS_INTRO = """
How close this implementation comes to the numbers and figures of the paper
(`paper/bid-running-3d.txt`, Sec. IV and V). This page is generated: regenerate it with

```bash
python examples/reproduce_paper.py --out /tmp/repro --docs docs   # full run, rewrites this page
bid-wbc reproduce --out /tmp/repro [--quick]                      # figures + table only
```

Choices that hold for the whole page:

- **Pipeline.** The paper's figures run the template with the point-foot projection (29) on the
  point-mass simulator at 1 kHz, as the paper did (Sec. IV). Fig. 12 applies the template's force
  unprojected (tracker `direct`), as the paper's Fig. 12 does. The whole-body QP is timed and
  cross-checked once (Fig. 9, force in y): for the point-mass robot it reproduces the projection
  run to micrometres.
- **Robustness limits** use the Fig. 9 setting (12 s at a constant 1 m/s joystick from rest,
  constant force from 4 s to 8 s), bisection on survive / fall; the downward limit is repeated
  at 0, 2 and 3 m/s because it depends on the speed, and at 1 m/s with stance replanning
  (`template.replan_stance`, which the paper's runs do not use). The lateral bisection stops
  at 100 kN.
- **Fig. 10/11** use Delta x_com,TD = 0; each speed starts at that speed and is measured on its
  last complete stance; "unchanged" means within 1 % of the 0 m/s peak, searched on 0-30 m/s.
- **Fig. 12** "range of deviation" is max - min within one stance along x and along y; the row
  gives the larger (both are listed).
- Where the paper gives no number the table shows "-" and says what the paper claims.

The full run takes one to two minutes on a 2-core machine; `tests/test_reproduce.py` runs the
quick variant (short runs, few speeds, coarse bisections) in about 15 s.
"""


def _task_count(settings: Settings) -> int:
    count = 1 + 1 + 4  # fig7, fig8, fig9 (unperturbed + three axes)
    count += 2 + (1 if settings.down_speeds else 0) + 2  # downward (twice), sweep, lateral, leg limit
    count += 3 + 1  # speeds (grid, threshold grid, analysis), fig12
    count += (1 if settings.qp_crosscheck else 0) + 1 + 1  # QP cross-check, bench, table
    return count


def reproduce(out_dir: str | Path, quick: bool = False, progress: bool = True,
              docs_dir: str | Path | None = None) -> dict:
    """Run every reproduction and write figures, ``reproduction.md`` and ``reproduction.json``.

    ``quick``: short runs, few speeds, coarse bisections (for tests; not the documented numbers).
    ``progress``: print one line per step to stderr.  Returns the JSON content as a dict.
    """
    settings = Settings.quick_settings() if quick else Settings.full()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bar = Progress(_task_count(settings), enabled=progress)
    sections: dict[str, Section] = {}

    sections["fig7"] = step(bar, "fig7 accelerate", lambda: fig7.run(settings, out))
    sections["fig8"] = step(bar, "fig8 joystick", lambda: fig8.run(settings, out))
    sections["fig9"] = fig9.run(settings, out, bar)

    lim = sections["limits"] = Section()
    step(bar, f"downward limit at {settings.limit_speed:g} m/s (bisection)",
         lambda: limits.run_downward(settings, lim))
    step(bar, f"downward limit at {settings.limit_speed:g} m/s, stance replanning (bisection)",
         lambda: limits.run_downward_replan(settings, lim))
    if settings.down_speeds:
        step(bar, "downward limit at " + ", ".join(f"{v:g}" for v in settings.down_speeds) + " m/s",
             lambda: limits.run_downward_sweep(settings, lim))
    step(bar, f"lateral limit up to {settings.lateral_bound:.0f} N",
         lambda: limits.run_lateral(settings, lim))
    step(bar, f"lateral limit with a {settings.leg_limit:g} m leg (bisection)",
         lambda: limits.run_lateral_leg_limit(settings, lim))
    limits.finish_downward(settings, lim)
    limits.finish_downward_replan(settings, lim)
    limits.finish_lateral(settings, lim)

    sections["speeds"] = speeds.run(settings, out, bar)
    sections["fig12"] = step(bar, "fig12 CMP deviation (direct)", lambda: fig12.run(settings, out))

    comp = sections["compute"] = Section()
    if settings.qp_crosscheck:
        step(bar, "QP cross-check (fig9 force y)",
             lambda: compute.run_qp_crosscheck(settings, comp, sections["fig9"]))
    step(bar, "loop speed (projection, QP)", lambda: compute.run_bench(settings, comp))

    results: dict = {}
    with bar.task("table"):
        for section in sections.values():
            results.update(section.metrics)
        figures = [p.name for s in sections.values() for p in s.figures]
        results["meta"] = {
            "quick": quick, "date": datetime.date.today().isoformat(),
            "wall_time_s": bar.elapsed(),
            "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, "
                       f"Python {platform.python_version()}",
            "pipeline": f"template + {PIPELINE} (29) + point-mass simulator at 1 kHz (paper "
                        "figures); Fig. 12 with the template's force unprojected; QP where stated",
            "figures": figures,
            "settings": plain(asdict(settings)),
            "required_keys": list(REQUIRED_KEYS),
        }
        results["details"] = plain({name: s.details for name, s in sections.items()})
        write_json(results, out / "reproduction.json")
        write_markdown(results, out / "reproduction.md")
        if docs_dir is not None:
            docs = Path(docs_dir)
            images = docs / "img" / "repro"
            images.mkdir(parents=True, exist_ok=True)
            for name in figures:
                shutil.copyfile(out / name, images / name)
            write_markdown(results, docs / "reproduction.md", image_prefix="img/repro/",
                           title="Reproduction of the paper's simulations", intro=DOCS_INTRO)
    # the table's own time is part of the run
    results["meta"]["wall_time_s"] = bar.elapsed()
    write_json(results, out / "reproduction.json")
    return results
