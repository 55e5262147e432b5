"""The paper-versus-ours table: ``reproduction.json`` and ``reproduction.md``.

JSON layout: every metric is a top-level key holding ``{"ours", "paper", "unit", "figure",
"definition", "note"}`` (plus ``"reference"`` where an independent implementation's value is
known); ``"paper"`` is null where the paper gives no number.  Two more top-level keys: ``"meta"``
(mode, wall time, machine) and ``"details"`` (every intermediate number, per section).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from .common import plain

# (section title, figure files, metric keys, setup sentence)
SECTIONS = [
    ("Fig. 7: force profiles", ["fig7_force_profiles.png"], ["fig7_periodic_force_change_N"],
     "Scenario `fig7_accelerate`: from rest to 3 m/s forward, then to -2 m/s, then running on the "
     "spot; the applied leg force (projection (29)) in x, y and z."),
    ("Fig. 8: joystick tracking", ["fig8_joystick_tracking.png"],
     ["fig8_td_position_error_rms_mm", "fig8_heading_error_rms_deg"],
     "Scenario `fig8_joystick` (16 s of linearly interpolated joystick keyframes with turning). "
     "Left: top view; right: x and y of the CoM and of the joystick's nominal path; headings "
     "(joystick heading, direction of the nominal path, CoM heading = direction of its "
     "displacement over two steps, which cancels the sway); the joystick input; the CoM's "
     "distance from its touch-down target at every touch-down."),
    ("Fig. 9: constant external forces", ["fig9_phase_plots.png"], ["limit_cycle_distance_mm"],
     "Scenarios `fig9_force_x|y|z`: 12 s at 1 m/s, -50 N in x, y or z from 4 s to 8 s. Left: "
     "phase plots in the paper's colours (perturbation inactive: stance green, flight blue; "
     "active: stance red, flight blue; the star is the initial state), Delta = CoM - joystick "
     "position. Right: distance between successive same-leg touch-down states."),
    ("Robustness limits", [], ["lateral_force_survived_N", "lateral_leg_length_max_m",
                               "lateral_force_leg_limited_N", "downward_force_limit_N",
                               "downward_force_limit_replan_N"],
     "Bisection on survive / fall of 12 s runs at 1 m/s (the Fig. 9 setting) with the constant "
     "force from 4 s to 8 s; lateral force in -y, downward in -z; no leg-length limit unless stated."),
    ("Fig. 10 and 11: speeds 0-15 m/s", ["fig10_force_compression.png", "fig11_force_profiles.png"],
     ["speed_force_unchanged_up_to_mps", "fig10_stiffness_ratio", "fig11_fz_spread_percent"],
     "Sway offset 0 (F_y = 0 as in the paper's Fig. 11); each speed is a run that starts at that "
     "speed and is measured on its last complete stance; projection (29)."),
    ("Fig. 12: CMP deviation without the projection", ["fig12_cmp_deviation.png"],
     ["cmp_first_stance_mm", "cmp_steady_mm"],
     "Tracker `direct` (the template's leg force applied unprojected), from rest with a constant "
     "2 m/s joystick; stance phases pieced together along the time axis like the paper."),
    ("Compute", [], ["loop_ticks_per_s", "loop_qp_ticks_per_s", "qp_crosscheck_com_gap_mm"],
     "`bid_wbc.bench.bench_loop` on this machine."),
]

LABELS = {
    "fig7_periodic_force_change_N": "periodic gait: force change between the last two same-leg stances",
    "fig8_td_position_error_rms_mm": "touch-down position error (RMS)",
    "fig8_heading_error_rms_deg": "heading error over two steps (RMS)",
    "limit_cycle_distance_mm": "distance from a limit cycle at the end of each phase (max)",
    "lateral_force_survived_N": "largest lateral force survived for 4 s",
    "lateral_leg_length_max_m": "leg length under 10 kN lateral",
    "lateral_force_leg_limited_N": "largest lateral force with a 1.5 m leg limit",
    "downward_force_limit_N": "largest downward force survived for 4 s",
    "downward_force_limit_replan_N": "downward force, stance replanning",
    "speed_force_unchanged_up_to_mps": "max |F_leg| unchanged up to",
    "fig10_stiffness_ratio": "secant / initial stiffness (slowest, fastest)",
    "fig11_fz_spread_percent": "F_z spread across speeds",
    "cmp_first_stance_mm": "CMP range of deviation, first stance",
    "cmp_steady_mm": "CMP range of deviation, steady running",
    "loop_ticks_per_s": "loop speed, projection",
    "loop_qp_ticks_per_s": "loop speed, whole-body QP",
    "qp_crosscheck_com_gap_mm": "QP cross-check: CoM gap to the projection run (Fig. 9 y)",
}


def fmt(value: Any) -> str:
    """A number, a dict of numbers or None as short text."""
    if value is None:
        return "-"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {fmt(v)}" for k, v in value.items())
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int, float)):
        if not math.isfinite(value):
            return str(value)
        mag = abs(value)
        if mag >= 1000:
            return f"{value:,.0f}"
        if mag >= 100:
            return f"{value:.0f}"
        if mag >= 10:
            return f"{value:.1f}"
        if mag >= 0.1 or mag == 0:
            return f"{value:.2f}"
        return f"{value:.2g}"
    return str(value)


def with_unit(value: Any, unit: str, at_least: bool = False) -> str:
    text = fmt(value)
    if at_least and text != "-":
        text = ">= " + text
    return text if text == "-" or unit in ("-", "") else f"{text} {unit}"


def write_json(results: dict, path: Path) -> Path:
    path.write_text(json.dumps(plain(results), indent=2, allow_nan=False) + "\n")
    return path


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def verdict(m: dict, rel: float = 0.15) -> str:
    """Short comparison of ours with the paper's number."""
    ours, paper = m.get("ours"), m.get("paper")
    if ours is None:
        return "not measured (see note)"
    if not isinstance(paper, (int, float)) or isinstance(paper, bool):
        return "paper gives no number"
    if not isinstance(ours, (int, float)):
        return "see note"
    if m.get("higher_is_fine") and ours >= paper:
        return f"faster: {ours / paper:.1f} x the paper's"
    if m.get("paper_survived") and ours >= paper:
        return "consistent: survives the paper's force" + (" and the search's bound"
                                                            if m.get("at_least") else "")
    if paper == 0:
        return "close to the paper's 0" if abs(ours) < 1.0 else "**differs** from the paper's 0"
    ratio = ours / paper
    if abs(ratio - 1.0) <= rel:
        return f"matches (within {rel * 100:.0f} %)"
    return f"**differs**: {ratio:.2f} x the paper"


def summary_table(results: dict) -> list[str]:
    lines = ["| Figure | Quantity | Paper | Ours | Comparison |", "|---|---|---|---|---|"]
    for _, _, keys, _ in SECTIONS:
        for key in keys:
            m = results.get(key)
            if not m:
                continue
            paper = with_unit(m["paper"], m["unit"])
            if "reference" in m:
                paper += f" (independent impl.: {with_unit(m['reference'], m['unit'])})"
            lines.append(f"| {m['figure']} | {_cell(LABELS.get(key, key))} | {_cell(paper)} | "
                         f"{_cell(with_unit(m['ours'], m['unit'], m.get('at_least', False)))} | "
                         f"{_cell(verdict(m))} |")
    return lines


def differences(results: dict, rel: float = 0.15) -> list[str]:
    """Bullets for the metrics whose value is more than ``rel`` away from the paper's."""
    bullets = []
    for _, _, keys, _ in SECTIONS:
        for key in keys:
            m = results.get(key)
            if not m or not isinstance(m.get("paper"), (int, float)) \
                    or not isinstance(m.get("ours"), (int, float)):
                continue
            if verdict(m, rel).startswith("**differs**"):
                ours, paper = m["ours"], m["paper"]
                bullets.append(f"- **{LABELS.get(key, key)}**: ours "
                               f"{with_unit(ours, m['unit'], m.get('at_least', False))}, "
                               f"paper {with_unit(paper, m['unit'])}. {m['note']}")
    if not bullets:
        return []
    return ([f"## Where ours differs from the paper (by more than {rel * 100:.0f} %)", ""]
            + bullets + [""])


def markdown(results: dict, image_prefix: str = "", title: str | None = None,
             intro: str = "") -> str:
    """The page: header, summary table, one section per figure with its images and definitions."""
    meta = results.get("meta", {})
    lines = [f"# {title or 'Paper versus ours: BID running in 3D (Sec. IV-V)'}", ""]
    if intro:
        lines += [intro.strip(), ""]
    mode = ("**quick run** (short durations, few speeds, coarse bisections: not the documented "
            "numbers)" if meta.get("quick") else "full run")
    lines += [f"Generated by `bid-wbc reproduce` ({mode}) on {meta.get('date', '?')} in "
              f"{meta.get('wall_time_s', float('nan')):.0f} s on {meta.get('machine', '?')}. "
              f"Pipeline: {meta.get('pipeline', '')}.", ""]
    lines += ["## Summary", "", "Each quantity's definition and, where ours differs, the reason "
              "are given in the sections below the table.", ""] + summary_table(results) + [""]
    lines += differences(results)
    for title_, images, keys, setup in SECTIONS:
        lines += [f"## {title_}", "", setup, ""]
        for image in images:
            if image in meta.get("figures", []):
                lines += [f"![{image}]({image_prefix}{image})", ""]
        for key in keys:
            m = results.get(key)
            if not m:
                continue
            lines.append(f"- **{LABELS.get(key, key)}** (`{key}`): ours "
                         f"{with_unit(m['ours'], m['unit'], m.get('at_least', False))}, "
                         f"paper {with_unit(m['paper'], m['unit'])}. "
                         f"Definition: {m['definition']}. {m['note']}")
        lines.append("")
    lines += ["## JSON", "",
              "`reproduction.json` holds every metric above as a top-level key "
              "`{\"ours\", \"paper\", \"unit\", \"figure\", \"definition\", \"note\"}` (`paper` is "
              "null where the paper gives no number; `reference` is an independent "
              "implementation's value where known), plus `meta` and `details` (every "
              "intermediate number, including each bisection run).", ""]
    return "\n".join(lines)


def write_markdown(results: dict, path: Path, image_prefix: str = "", title: str | None = None,
                   intro: str = "") -> Path:
    path.write_text(markdown(results, image_prefix, title, intro))
    return path
