"""Robustness limits (Sec. IV): the largest constant lateral and downward forces survived, by
bisection on survive / fall.

Setting (documented in docs/reproduction.md): the Fig. 9 runs, i.e. a 12 s run at a constant
joystick speed of 1 m/s from rest, the force acting from 4 s to 8 s, projection (29), no
leg-length limit (as in the paper).  "Survived" = the run ends with ``status == "ok"``.  The
lateral force points in -y (the sign of Fig. 9); the downward force in -z.  The downward limit
is also bisected with stance replanning (``template.replan_stance``, an option of Sec. III-F
that the paper's runs do not use).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ..config import ControllerConfig

from ..analysis import phase_intervals
from .common import Section, Settings, constant_run, metric, paper_controller

STRIDE = 0.436  # [s] one step of the paper's gait (stance 0.15 s + flight), for the onset scan


def probe(force_vector: Callable[[float], tuple[float, float, float]], settings: Settings,
          speed: float | None = None, max_leg_length: float | None = None,
          controller: ControllerConfig | None = None) -> Callable[[float], dict]:
    """A function force [N] -> record of one run (status, leg length, lowest CoM); ``controller``
    defaults to the paper's."""
    def run_one(force: float) -> dict:
        result = constant_run(settings.limit_speed if speed is None else speed,
                              settings.limit_duration, force_vector(force), settings.limit_push,
                              max_leg_length=max_leg_length, controller=controller)
        log = result.log
        return {"force_N": float(force), "survived": result.summary["status"] == "ok",
                "reason": result.summary["reason"],
                "max_leg_length_m": float(result.summary["max_leg_length"]),
                "min_com_height_m": float(log["com_pos"][:, 2].min()) if len(log["t"]) else float("nan")}
    return run_one


def bisect(run_one: Callable[[float], dict], lo: float, hi: float, tol: float) -> dict:
    """Largest force in [lo, hi] that survives, to ``tol`` [N].

    Checks ``hi`` first: if it survives, the result is ``hi`` with ``survived_bound``.  If ``lo``
    falls, the result is ``lo`` with ``below_bracket``.  Assumes one survive/fall boundary.
    """
    runs = [run_one(hi)]
    if runs[-1]["survived"]:
        return {"limit_N": hi, "survived_bound": True, "below_bracket": False, "runs": runs,
                "limit_run": runs[-1], "first_fall": None}
    top = runs[-1]
    runs.append(run_one(lo))
    if not runs[-1]["survived"]:
        return {"limit_N": lo, "survived_bound": False, "below_bracket": True, "runs": runs,
                "limit_run": runs[-1], "first_fall": runs[-1]}
    bottom = runs[-1]
    while top["force_N"] - bottom["force_N"] > tol:
        record = run_one(0.5 * (top["force_N"] + bottom["force_N"]))
        runs.append(record)
        if record["survived"]:
            bottom = record
        else:
            top = record
    return {"limit_N": bottom["force_N"], "survived_bound": False, "below_bracket": False,
            "runs": runs, "limit_run": bottom, "first_fall": top,
            "resolution_N": top["force_N"] - bottom["force_N"]}


def downward(force: float) -> tuple[float, float, float]:
    return (0.0, 0.0, -force)


def lateral(force: float) -> tuple[float, float, float]:
    return (0.0, -force, 0.0)


def run_downward(settings: Settings, section: Section) -> None:
    """The downward limit at the Fig. 9 speed, into ``section.details``."""
    section.details["downward"] = bisect(probe(downward, settings), *settings.down_bracket,
                                         settings.down_tol)


def run_downward_replan(settings: Settings, section: Section) -> None:
    """The downward limit at the Fig. 9 speed with stance replanning, into ``section.details``."""
    section.details["downward_replan"] = bisect(
        probe(downward, settings, controller=paper_controller(replan_stance=True)),
        *settings.down_replan_bracket, settings.down_tol)


def run_downward_sweep(settings: Settings, section: Section) -> None:
    """The downward limit at the extra speeds (coarser), into ``section.details``."""
    sweep = section.details.setdefault("downward_speed_sweep", {})
    for speed in settings.down_speeds:
        res = bisect(probe(downward, settings, speed=speed), *settings.down_bracket,
                     settings.down_speed_tol)
        sweep[f"{speed:g}"] = {"limit_N": res["limit_N"], "resolution_N": res.get("resolution_N"),
                               "survived_bound": res["survived_bound"],
                               "below_bracket": res["below_bracket"]}


def finish_downward(settings: Settings, section: Section) -> None:
    res = section.details["downward"]
    weight = 50.0 * 9.81
    sweep = section.details.get("downward_speed_sweep", {})
    sweep_txt = ", ".join(f"{v['limit_N']:.0f} N at {k} m/s" for k, v in sweep.items())
    flags = (" (the bracket's upper end survived: the limit is higher)" if res["survived_bound"]
             else " (the bracket's lower end fell: the limit is lower)" if res["below_bracket"] else "")
    low = res["limit_run"]["min_com_height_m"]
    section.metrics["downward_force_limit_N"] = metric(
        res["limit_N"], 750.0, "N", "Sec. IV",
        f"largest constant downward force survived for {settings.limit_push[1] - settings.limit_push[0]:g} s "
        f"at {settings.limit_speed:g} m/s (bisection to {res.get('resolution_N', 0):.0f} N on a "
        f"{settings.limit_duration:g} s run)",
        f"{res['limit_N'] / weight:.2f} x body weight (paper: about 1.5 x){flags}. "
        + (f"Other speeds: {sweep_txt}. " if sweep_txt else "")
        + f"Near the limit the robot survives by running lower and lower (lowest CoM {low:.2f} m) "
        "until the CoM reaches the floor, the paper's failure mode ('it would finally collide "
        "with the ground'); the model has no minimum leg length. We do not know the paper's "
        "speed or push timing, which move the limit.")


def finish_downward_replan(settings: Settings, section: Section) -> None:
    res, plain_limit = section.details["downward_replan"], section.details["downward"]["limit_N"]
    flags = (" (the bracket's upper end survived: the limit is higher)" if res["survived_bound"]
             else " (the bracket's lower end fell: the limit is lower)" if res["below_bracket"] else "")
    section.metrics["downward_force_limit_replan_N"] = metric(
        res["limit_N"], None, "N", "Sec. III-F (extra)",
        "as downward_force_limit_N with template.replan_stance = true: every stance tick replans "
        "the rest of the stance from the measured state to the take-off state of the touch-down "
        f"plan (bisection to {res.get('resolution_N', 0):.0f} N on [{settings.down_replan_bracket[0]:.0f}, "
        f"{settings.down_replan_bracket[1]:.0f}] N)",
        f"{res['limit_N'] / plain_limit:.2f} x the limit without replanning{flags}. The paper "
        "names stance replanning as an option (Sec. III-F) and gives no number for it. Without "
        "replanning the stance plays back a plan that knows nothing of the push and takes off "
        "slower than planned; with it the stance is replanned towards the planned take-off. Near "
        "the limit it no longer gets there: in the frozen last 10 % of the stance the push acts "
        "uncompensated, and with the point foot (29) the replanned horizontal corrections, which "
        "grow towards the end of the stance, are mostly projected away, so the applied leg force "
        "stays far below the replanned one; the robot runs lower and lower until the CoM reaches "
        f"the floor (lowest CoM at the limit {res['limit_run']['min_com_height_m']:.2f} m).")


def stance_leg_lengths(log: dict) -> tuple[np.ndarray, np.ndarray]:
    """Start time [s] and longest leg |CoM - foot| [m] of every stance."""
    starts, lengths = [], []
    for a, b in phase_intervals(log["phase"], 1):
        leg = int(log["stance_leg"][a])
        starts.append(float(log["t"][a]))
        lengths.append(float(np.linalg.norm(log["com_pos"][a:b] - log["foot_pos"][a:b, leg],
                                            axis=1).max()))
    return np.array(starts), np.array(lengths)


def run_lateral(settings: Settings, section: Section) -> None:
    """Lateral bisection up to the bound, one run at the paper's 10 kN (its longest leg, and the
    leg length of steady pushed running) and, in full runs, the longest leg for push onsets
    spread over one stride."""
    section.details["lateral"] = bisect(probe(lateral, settings), 0.0, settings.lateral_bound,
                                        settings.lateral_tol)
    result = constant_run(settings.limit_speed, settings.limit_duration,
                          lateral(settings.lateral_paper), settings.limit_push)
    starts, lengths = stance_leg_lengths(result.log)
    t0, t1 = settings.limit_push
    steady = lengths[(starts >= t0 + 0.5 * (t1 - t0)) & (starts < t1)]
    section.details["lateral_at_paper_force"] = {
        "force_N": settings.lateral_paper, "survived": result.summary["status"] == "ok",
        "max_leg_length_m": float(result.summary["max_leg_length"]),
        "steady_leg_length_m": float(np.median(steady)) if len(steady) else float("nan")}
    scan = {}
    for k in range(settings.onset_scan):
        start = t0 + k * STRIDE / settings.onset_scan
        res = constant_run(settings.limit_speed, start + 4.0, lateral(settings.lateral_paper),
                           (start, start + 4.0))
        scan[f"{start - t0:.3f}"] = float(res.summary["max_leg_length"])
    section.details["lateral_onset_scan_max_leg_m"] = scan


def run_lateral_leg_limit(settings: Settings, section: Section) -> None:
    res = bisect(probe(lateral, settings, max_leg_length=settings.leg_limit),
                 *settings.leg_limit_bracket, settings.leg_limit_tol)
    section.details["lateral_leg_limited"] = res


def finish_lateral(settings: Settings, section: Section) -> None:
    res = section.details["lateral"]
    paper_run = section.details["lateral_at_paper_force"]
    scan = section.details.get("lateral_onset_scan_max_leg_m", {})
    limited = section.details.get("lateral_leg_limited")
    scan_txt = (f" Over {len(scan)} push onsets spread across one step the longest leg is "
                f"{min(scan.values()):.0f}-{max(scan.values()):.0f} m (the first stances after the "
                "onset are the longest);" if scan else "")
    bound_leg = res["limit_run"]["max_leg_length_m"]
    per_kn = paper_run["max_leg_length_m"] / (settings.lateral_paper / 1000.0)
    if res["survived_bound"]:
        text = (f"Survives the upper bound of the bisection ({settings.lateral_bound:.0f} N, legs "
                f"{bound_leg:.0f} m): with no leg-length limit (as in the paper) the lateral "
                f"limit is unbounded; the leg length grows linearly with the force.")
    else:
        text = f"Falls between {res['limit_N']:.0f} N and {res['first_fall']['force_N']:.0f} N."
    section.metrics["lateral_force_survived_N"] = metric(
        res["limit_N"], 10_000.0, "N", "Sec. IV",
        f"largest constant lateral (-y) force survived for {settings.limit_push[1] - settings.limit_push[0]:g} s "
        f"at {settings.limit_speed:g} m/s, bisection on [0, {settings.lateral_bound:.0f}] N",
        text + " The paper reports 10,000 N as 'still running', a survived force, not a limit.",
        at_least=res["survived_bound"], paper_survived=True)
    section.metrics["lateral_leg_length_max_m"] = metric(
        paper_run["max_leg_length_m"], 78.0, "m", "Sec. IV",
        f"longest stance leg |CoM - foot| under the paper's {settings.lateral_paper:.0f} N lateral force",
        f"Ours {per_kn:.1f} m per kN ({bound_leg:.0f} m at the bound).{scan_txt} in steady pushed "
        f"running the leg is about {paper_run['steady_leg_length_m']:.0f} m. Ours stays shorter "
        "than the paper's 78 m; the paper does not give the speed, the push timing or how it "
        "measured the leg, and we have not found the cause.")
    if limited is not None:
        section.metrics["lateral_force_leg_limited_N"] = metric(
            limited["limit_N"], None, "N", "Sec. IV (extra)",
            f"as lateral_force_survived_N but the simulator stops the run when the leg exceeds "
            f"{settings.leg_limit:g} m (bisection to {limited.get('resolution_N', 0):.0f} N)",
            "With a finite leg the lateral limit is finite: the unbounded figure above comes "
            "from the model's unlimited leg length.")
