"""The page of the multibody comparison (``multibody.md``): the prose, the summary and the
per-scenario tables, written from the measured results (``multibody.json``'s dict) and the
controllers' settings.  Every number on the page comes from those results, the runs' templates
(``meta.runs``) or the method's own constants (:mod:`.metrics`), never typed into the text.
"""
from __future__ import annotations

import math

from ...config import ControllerConfig
from ..table import fmt
from .experiments import RUNS, SCENARIOS
from .figures import FORCE_STANCES, in_words
from .metrics import EARLY, SPEED_WINDOW

__all__ = ["ROWS", "table", "observations", "wbc_weights", "yaw_note", "fall_note", "intro",
           "markdown"]

ROWS = (
    ("status", "status", None),
    ("steps", "stances", None),
    ("speed_last5_mps", f"mean speed, last {SPEED_WINDOW:g} s [m/s]", 1.0),
    ("td_error_mean_m", "touch-down error at the first stance tick, mean [mm]", 1e3),
    ("td_error_max_m", "touch-down error at the first stance tick, max [mm]", 1e3),
    ("td_ballistic_error_median_m", "touch-down error at the z_TD crossing (ballistic), median [mm]", 1e3),
    ("td_ballistic_error_max_m", "touch-down error at the z_TD crossing (ballistic), max [mm]", 1e3),
    ("td_height_mean_m", "CoM height at the first stance tick - z_TD, mean [mm]", 1e3),
    ("foot_error_max_m", "stance foot - its target, max [mm]", 1e3),
    ("slip_max_m", "slip per stance, max [mm]", 1e3),
    ("tilt_max_deg", "torso tilt, max [deg]", 1.0),
    ("heading_error_max_rad", "heading error, max [rad]", 1.0),
    ("heading_stride_mean_max_rad", "heading error, stride mean, max [rad]", 1.0),
    ("force_tracking_qp", "force tracking, QP plan vs f_leg_des (median stance) [%]", 100.0),
    ("force_tracking_measured", "force tracking, applied vs f_leg_des (median stance) [%]", 100.0),
    ("force_tracking_measured_max", "force tracking, applied vs f_leg_des (worst stance) [%]", 100.0),
    ("torque_ratio_max", "max \\|tau\\| / limit [%]", 100.0),
    ("qp_fallbacks", "QP fallbacks [ticks]", None),
)
"""(run key, row label, scale to the label's unit; None: as it is) of a scenario's table."""


def _cell(run: dict, key: str, scale: float | None) -> str:
    """Run ``run``'s ``key`` times ``scale`` as table text."""
    value = run.get(key)
    if key == "status":
        return "ok" if value == "ok" else f"**fell at {fmt(run.get('fall_time_s'))} s**"
    if value is None:
        return "-"
    if scale is None:
        return str(value)
    value = value * scale
    if key == "td_height_mean_m" or abs(value) >= 0.1 or value == 0:
        return fmt(value)
    return f"{value:.2g}"


def table(entry: dict) -> list[str]:
    """The scenario's table: a row per :data:`ROWS` entry, a column per run."""
    runs = entry["runs"]
    lines = ["| quantity | " + " | ".join(label for _, label in RUNS) + " |",
             "|---|" + "---|" * len(RUNS)]
    for key, label, scale in ROWS:
        lines.append(f"| {label} | " + " | ".join(_cell(runs[k], key, scale) for k, _ in RUNS)
                     + " |")
    return lines


def _mm(value) -> str:
    """A length [m] in millimetres."""
    return "-" if value is None else f"{value * 1e3:.1f} mm"


def _um(value) -> str:
    """A small length [m] in micrometres (in metres below 1e-8 m)."""
    if value is None:
        return "-"
    return f"{value:.1e} m" if abs(value) < 1e-8 else f"{value * 1e6:.2g} um"


def observations(entry: dict, spec_key: str) -> list[str]:
    """Sentences on where the point mass and the biped differ, from the numbers."""
    runs = entry["runs"]
    pm, pb, pd, bp = (runs[k] for k, _ in RUNS)
    pushed = spec_key.startswith("push")
    lines = []
    if pd["td_ballistic_error_median_m"] is not None:
        lines.append(
            "- **The template is dead-beat on its own plant.** With its leg force applied "
            "unprojected, the point mass crosses z_TD at the planned touch-down point to "
            f"{_um(pd['td_ballistic_error_median_m'])} (median; round-off)"
            + (f", except after the push, which acts in flight where no leg can correct it "
               f"({_mm(pd['td_ballistic_error_max_m'])} at most)" if pushed else "")
            + ". Through the whole-body QP the point foot can only push along the leg (the QP "
            "equals the projection (29)), so the applied force differs from f_leg_des by "
            f"{fmt((pb['force_tracking_measured'] or 0) * 100)} % and the crossing misses by "
            f"{_mm(pb['td_ballistic_error_median_m'])} (biped's template; paper's: "
            f"{_mm(pm['td_ballistic_error_median_m'])}), the same every step: the next stance "
            "starts from the measured state. At the first stance tick the CoM is up to one tick "
            "past the crossing, so that figure also holds the tick's sampling (< speed x "
            f"{entry['dt_s'] * 1e3:g} ms).")
    if bp["td_error_mean_m"] is not None:
        early = bp.get("td_early_mean_s")
        lines.append(
            f"- **The biped's touch-down errors** are {_mm(bp['td_error_mean_m'])} on average "
            f"({_mm(bp['td_error_max_m'])} at most) at the first stance tick. Two parts: the "
            "ballistic flight itself aims "
            f"{_mm(bp['td_ballistic_error_median_m'])} (median) off the target, because the "
            "take-off state of the stance before was off (next item); and the foot meets the "
            f"floor early, with the CoM {fmt((bp['td_height_mean_m'] or 0) * 1e3)} mm above z_TD "
            + (f"({fmt(early * 1e3)} ms before it would cross z_TD), " if early is not None else "")
            + "so the stance starts before the CoM reaches the planned point"
            + (" (here the two partly cancel)" if (bp["td_ballistic_error_median_m"] or 0)
               > bp["td_error_mean_m"] else "") + ". The template "
            "plans each stance from the measured touch-down state, so the errors do not add up; "
            f"the stance foot lands within {_mm(bp['foot_error_max_m'])} of its target and "
            f"slips at most {_mm(bp['slip_max_m'])}.")
    dv, dvq, fdv = (bp.get(k) for k in ("impulse_dv_mean_abs_mps", "impulse_dv_qp_mean_abs_mps",
                                       "flight_dv_mean_abs_mps"))
    flight = bp.get("flight_time_mean_s")
    if dv is not None:
        lines.append(
            f"- **Force.** The QP's planned CoM force follows f_leg_des to "
            f"{fmt(bp['force_tracking_qp'] * 100)} % (RMS / peak, median stance), the force "
            f"MuJoCo measures to {fmt(bp['force_tracking_measured'] * 100)} % (worst stance "
            f"{fmt(bp['force_tracking_measured_max'] * 100)} %). The QP gives up some CoM force "
            f"against its other tasks (the angular-momentum task that holds the torso weighs "
            f"{entry.get('w_angular', '?')}, the CoM momentum task {entry.get('w_momentum', '?')}) "
            "and its limits (centre of pressure within the sole, friction pyramid, the contact "
            "ramp); the gap between plan and measurement is the plant's (MuJoCo's soft contacts "
            "on its own model of the URDF). Integrated over a stance, "
            f"applied minus desired changes the CoM velocity by ({dv[0]:.3f}, {dv[1]:.3f}, "
            f"{dv[2]:.3f}) m/s (mean |x|, |y|, |z|; the QP plan alone: ({dvq[0]:.3f}, "
            f"{dvq[1]:.3f}, {dvq[2]:.3f}) m/s), and the foot still touching the floor after the "
            f"planned lift-off adds ({fdv[0]:.3f}, {fdv[1]:.3f}, {fdv[2]:.3f}) m/s: over a "
            + (f"{flight:.2f} s " if flight is not None else "")
            + "flight a few centimetres per second make the centimetres of the ballistic "
            "part above.")
        dve = bp.get("impulse_dv_qp_early_mean_abs_mps")
        if dve is not None and dvq[1] > 0 and dv[2] > 0:
            lines.append(
                f"  Lateral: the plan's own error is {dvq[1] / max(dv[1], 1e-12) * 100:.0f} % of "
                f"the measured one, and its first {EARLY * 1e3:.0f} ms alone carry "
                f"{dve[1]:.3f} m/s (the planned F_y jumps at touch-down while f_leg_des starts "
                "from 0, see the forces figure). Vertical: the plan is close "
                f"({dvq[2]:.3f} m/s) and {max(1 - dvq[2] / dv[2], 0) * 100:.0f} % of the "
                "measured error comes from the plant.")
    if bp["tilt_max_deg"] is not None:
        lines.append(
            f"- **Torso.** Tilt up to {fmt(bp['tilt_max_deg'])} deg; the heading error reaches "
            f"{fmt(bp['heading_error_max_rad'])} rad while its mean over a stride stays within "
            f"{fmt(bp['heading_stride_mean_max_rad'])} rad. The yaw swings with the legs: the "
            "legs' fore-aft swing (one leg forward, the other back) carries yaw angular momentum "
            "about the hips, which turns the torso the other way in flight, where no ground "
            "torque can act, and back in the next stance. " + entry.get("yaw_note", "")
            + " The point mass has no torso (\"-\").")
    if bp["torque_ratio_max"] is not None:
        lines.append(
            f"- **Torques.** Largest \\|tau\\| / limit {fmt(bp['torque_ratio_max'] * 100)} %; "
            f"{fmt(bp['torque_at_limit_fraction'] * 100)} % of the ticks have a joint at its "
            "limit (red bars: those joints).")
    if bp["status"] != "ok":
        lines.append(f"- **Fall.** biped3d fell: {bp['reason']}. {entry.get('fall_note', '')}")
    if bp["qp_fallbacks"]:
        lines.append(f"- **QP fallbacks.** {bp['qp_fallbacks']} ticks of biped3d used the "
                     f"fallback (first at {fmt(bp['first_fallback_s'])} s).")
    return lines


def wbc_weights(controller: ControllerConfig) -> dict:
    """The stance weights of the angular-momentum and CoM momentum tasks of ``controller``'s
    [wbc] table, as text ({} when the table does not load)."""
    from ...wbc.settings import WbcSettings

    try:
        w = WbcSettings.from_table(controller.wbc)
    except Exception:  # noqa: BLE001 - a sentence, not a check
        return {}
    stance = dict(w.stance)
    return {"w_angular": f"{stance.get('w_angular_momentum', w.w_angular_momentum):g}",
            "w_momentum": f"{stance.get('w_momentum', w.w_momentum):g}"}


def yaw_note(controller: ControllerConfig) -> str:
    """How the controller's [wbc] table treats the yaw (from its values, not hard-coded)."""
    from ...wbc.settings import WbcSettings

    try:
        w = WbcSettings.from_table(controller.wbc)
    except Exception:  # noqa: BLE001 - a sentence, not a check
        return ""
    parts = [f"`controllers/{controller.name}.toml` weights the yaw row of the angular-momentum "
             f"task by {w.angular_momentum_yaw_weight:g} and holds the heading with the torso "
             f"task's yaw row (relative weight {w.torso_yaw_weight:g}, gains kp "
             f"{w.torso_yaw_kp:g}, kd {w.torso_yaw_kd:g} against {w.torso_kp:g}, {w.torso_kd:g} "
             "for roll and pitch): a soft spring, since holding the torso stiffly against the "
             "swing made it grow from stride to stride."]
    return " ".join(parts)


def fall_note(signs: dict | None) -> str:
    """What the log shows before a fall (:func:`~.metrics.fall_signs`), as a sentence."""
    if signs is None:
        return ""
    window = signs["window_s"]
    parts = []
    if signs["td_errors_m"] is not None:
        parts.append("touch-down errors of the last stances: "
                     + ", ".join(f"{v * 100:.1f}" for v in signs["td_errors_m"]) + " cm")
        parts.append("stance foot off its target by "
                     + ", ".join(f"{v * 100:.1f}" for v in signs["foot_errors_m"]) + " cm")
    for limit, start in signs["tilt_crossings_s"].items():
        parts.append(f"tilt above {limit:g} deg from {start:.2f} s")
    if signs["heading_error_max_rad"] is not None:
        parts.append(f"heading error {signs['heading_error_max_rad']:.2f} rad at most in "
                     f"those {window:g} s")
    if signs["first_fallback_s"] is not None:
        parts.append(f"QP fallbacks from {signs['first_fallback_s']:.2f} s "
                     f"({signs['fallbacks']} ticks)")
    if signs["low_com_from_s"] is not None:
        parts.append(f"CoM below {signs['low_com_height_m']:.2f} m from "
                     f"{signs['low_com_from_s']:.2f} s")
    return f"In the {window:g} s before: " + "; ".join(parts) + "." if parts else ""


def _legs(joints: list[str]) -> str:
    """The biped's legs from its actuated joints: "two 6-DOF legs"."""
    sides = [prefix for prefix in ("left_", "right_") if any(j.startswith(prefix) for j in joints)]
    dofs = {sum(j.startswith(prefix) for j in joints) for prefix in sides}
    if len(sides) == 2 and len(dofs) == 1 and sum(dofs) * 2 == len(joints):
        return f"two {dofs.pop()}-DOF legs"
    return f"legs with {len(joints)} actuated joints"


INTRO = """
The BID template plans for a {paper_mass} kg point mass with massless point feet. Here the same
scenarios run on that point mass (tracked by the whole-body QP, as in `bid-wbc run`) and on
`{robot}`, the {biped_mass} kg URDF biped (heavy torso, {legs} with flat feet) simulated in MuJoCo
with the whole-body QP of `controllers/{biped}.toml`. This page is generated; regenerate it with

```bash
bid-wbc reproduce --multibody --out DIR [--docs docs]        # or:
python examples/compare_multibody.py --out DIR [--docs docs] [--quick]
```

Runs, per scenario:

- **point mass (paper)**: `controllers/{paper}.toml` (sway offset {paper_sway} m), whole-body QP;
- **point mass, biped's template**: the same point mass and QP settings with the template
  parameters of `controllers/{biped}.toml` (sway offset {sway} m, swing height {swing} m), so it
  plans the motion the biped is asked to run: the fair reference;
- **point mass, biped's template, unprojected**: the same with the template's leg force applied
  as it is (tracker `direct`), which shows the template's own dead-beat property without the
  point foot's projection (29);
- **biped3d (MuJoCo)**: `simulate("biped3d", scenario, RunOptions(robot="biped3d"))`.

Definitions (all from the logs, `bid_wbc/reproduce/multibody/metrics.py`; the first {skip} stances, the
start from rest, are left out of the per-stance numbers):

- *touch-down error*: horizontal distance between the CoM at the first stance tick and the
  `com_td_target` logged on the tick before (the target the last stance planned); *at the z_TD
  crossing*: the same for the point where the CoM crosses z_TD on a force-free flight from the
  state of the tick before touch-down (the paper's touch-down event; for the biped, whose
  stance starts at the sensed foot contact, the point its flight was heading for);
- *foot error*: stance foot (`foot_pos`: the sole centre for the biped) at touch-down against the
  next foot target logged on the tick before; *slip*: largest horizontal travel of the stance
  foot while MuJoCo reports it in contact;
- *force tracking*: RMS(F - f_leg_des) / peak |f_leg_des| over a stance, {trim} ticks left out at
  each end (the contact ramp and the lift-off); F is the QP's planned CoM force (biped: the sum of
  the planned contact forces, `foot_force_qp`) or the force that acted (point mass: `f_leg`;
  biped: MuJoCo's measured ground force on both feet, `foot_force`);
- *tilt*: angle of the torso's z axis from vertical; *heading error*: torso yaw minus the
  joystick's heading, both after {after} s; *stride mean*: its mean from a touch-down to the next
  touch-down of the same leg;
- *mean speed*: horizontal CoM speed averaged over the last {window} s of the run (of a fallen run:
  the {window} s before the fall).
"""
"""The page's introduction; :func:`intro` fills in the placeholders."""


def intro(meta: dict) -> str:
    """The page's introduction: the runs and the definitions, with the runs' template values
    (``meta.runs``) and the method's constants (``meta``, :mod:`.metrics`)."""
    runs = meta["runs"]
    paper, mixed = runs["point_mass"]["template"], runs["point_mass_biped_template"]["template"]
    biped = runs["biped3d"]
    return INTRO.strip().format(
        paper_mass=f"{paper['mass']:g}", biped_mass=f"{biped['template']['mass']:g}",
        robot=biped["robot"], legs=_legs(meta["actuated_joints"]), biped=biped["controller"],
        paper=runs["point_mass"]["controller"], paper_sway=f"{paper['sway_offset']:g}",
        sway=f"{mixed['sway_offset']:g}", swing=f"{mixed['swing_height']:g}",
        skip=meta["skip_stances"], trim=meta["trim_ticks"], after=f"{meta['angles_after_s']:g}",
        window=f"{SPEED_WINDOW:g}")


def _span(values: list[float], scale: float) -> str | None:
    """The range of ``values`` (None left out) times ``scale`` as "lo-hi" (None: no value)."""
    values = sorted(v * scale for v in values if v is not None and math.isfinite(v))
    if not values:
        return None
    lo, hi = (f"{v:.2g}" if 0 < abs(v) < 0.1 else fmt(v) for v in (values[0], values[-1]))
    return lo if lo == hi else f"{lo}-{hi}"


def _scales_note(results: dict) -> str:
    """What the log scales of the steps figures span: the point mass's errors, from the runs."""
    entries = list(results["scenarios"].values())
    qp = _span([e["runs"][k]["td_error_mean_m"] for e in entries
                for k in ("point_mass", "point_mass_biped_template")], 1e3)
    direct = _span([e["runs"]["point_mass_direct"]["td_ballistic_error_median_m"]
                    for e in entries], 1e3)
    parts = ([f"the point mass's mean touch-down error through the QP is {qp} mm"] if qp else []) \
        + ([f"the unprojected one's median at the z_TD crossing {direct} mm"] if direct else [])
    return "log scales" + (": " + ", ".join(parts) if parts else "")


def markdown(results: dict, image_prefix: str = "") -> str:
    """The page (``multibody.md``) of ``results``; figures linked as ``image_prefix + name``."""
    meta = results["meta"]
    durations = sorted({e["duration_s"] for e in results["scenarios"].values()})
    mode = (f"**quick run** ({'/'.join(f'{d:g}' for d in durations)} s runs, few figures: not "
            "the documented numbers)" if meta["quick"] else "full run")
    lines = ["# The template on a point mass and on a multibody biped", ""]
    lines += [intro(meta), ""]
    lines += [f"Generated ({mode}) on {meta['date']} in {meta['wall_time_s']:.0f} s on "
              f"{meta['machine']}.", ""]
    lines += ["## Summary", "", "| scenario | " + " | ".join(l for _, l in RUNS) + " |",
              "|---|" + "---|" * len(RUNS)]
    for spec in SCENARIOS:
        entry = results["scenarios"].get(spec.key)
        if entry is None:
            continue
        cells = []
        for key, _ in RUNS:
            run = entry["runs"][key]
            text = _cell(run, "status", None)
            if run["td_error_mean_m"] is not None:
                text += f", touch-down {_cell(run, 'td_error_mean_m', 1e3)} mm mean"
            cells.append(text)
        lines.append(f"| {entry['title']} | " + " | ".join(cells) + " |")
    lines.append("")
    for spec in SCENARIOS:
        entry = results["scenarios"].get(spec.key)
        if entry is None:
            continue
        lines += [f"## {entry['title']}", "", f"Scenario: {entry['description']}.", ""]
        lines += table(entry) + [""]
        lines += observations(entry, spec.key) + [""]
        for name in entry["figures"]:
            lines += [f"![{name}]({image_prefix}{name})", ""]
    lines += ["## Figures", "",
              "Per scenario: `*_paths.png` CoM paths from above with the feet at touch-down "
              "(circles: point mass, crosses: biped) and the CoM height; `*_steps.png` per "
              "touch-down the CoM's and the stance foot's error and the force tracking of each "
              f"stance ({_scales_note(results)}); "
              f"`*_forces.png` {in_words(FORCE_STANCES)} stances of f_leg_des against the "
              "applied force (point mass "
              "with the biped's template; biped: QP-planned and MuJoCo-measured, both feet "
              "summed); `*_biped.png` the biped's joint torques against their limits, the ground "
              "force per foot, the torso's tilt and heading error. The orange band is the push.",
              "", "## JSON", "",
              "`multibody.json`: `meta` (mode, date, machine, wall time, the runs' controllers), "
              "`scenarios.<key>.runs.<run>` with the numbers of the tables (SI units: m, rad, "
              "deg for the tilt, ratios for the force tracking and torques) and more "
              "(`torque_ratio_per_joint` in `meta.actuated_joints` order, impulse errors, first "
              "fallback), and `scenarios.<key>.stances.<run>`: the per-stance records behind the "
              "figures.", ""]
    return "\n".join(lines)
