"""Fig. 10 and 11: leg force over leg compression and over stance time for running speeds
0-15 m/s, T_s = 0.15 s, no sway (Delta x_com,TD = 0, so F_y = 0 as in the paper's Fig. 11).

Each speed is one run that starts at the apex height with that forward speed and a constant
joystick; after a few strides (dead-beat) we take the last complete stance.  Compression
delta = l_TD - l with l = |CoM - stance foot| (mid-tick CoM, paired with the tick's force).

* "max |F_leg| unchanged": within ``force_tolerance`` (1 %) of the 0 m/s peak; the speed is the
  largest grid speed up to which every speed passes, refined by bisection.
* Stiffness: initial tangent stiffness k_0 (least-squares slope through the origin of |F| over
  delta for delta <= 20 % of the maximum compression), secant stiffness k_sec = |F| / delta at the
  maximum compression, and R^2 of a linear fit through the origin over the compression branch.
  k_sec / k_0 = 1 is a linear spring, < 1 degressive, > 1 progressive.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis import phase_intervals
from .common import (Section, Settings, constant_run, metric, paper_controller, save_figure,
                     setup_matplotlib, step)

INITIAL_FRACTION = 0.2


def steady_stance(speed: float, duration: float, tracker: str = "projection") -> dict:
    """Force and compression of the last complete stance of a run at ``speed`` [m/s]."""
    result = constant_run(speed, duration, tracker=tracker, controller=paper_controller(0.0),
                          start_speed=speed)
    log = result.log
    stances = [iv for iv in phase_intervals(log["phase"], 1) if iv.stop < len(log["t"])]
    if result.summary["status"] != "ok" or len(stances) < 2:
        return {"speed": speed, "ok": False, "reason": result.summary["reason"]}
    a, b = stances[-1]
    leg = int(log["stance_leg"][a])
    foot = log["foot_pos"][a, leg]
    length = np.linalg.norm(log["com_pos"][a:b + 1] - foot, axis=1)
    mid = 0.5 * (length[:-1] + length[1:])
    force = log["f_leg"][a:b]
    return {"speed": speed, "ok": True, "t_s": log["t_stance"][a:b] + 0.5 * (log["t"][1] - log["t"][0]),
            "force": force, "force_norm": np.linalg.norm(force, axis=1),
            "f_leg_des": log["f_leg_des"][a:b], "compression": length[0] - mid,
            "leg_td": float(length[0]), "com_height_min": float(log["com_pos"][a:b, 2].min())}


def stiffness(stance: dict) -> dict:
    """k_0, k_sec [N/m], their ratio and R^2 of the linear fit (module docstring)."""
    delta, force = stance["compression"], stance["force_norm"]
    i = int(np.argmax(delta))
    d, f = delta[: i + 1], force[: i + 1]
    early = d <= INITIAL_FRACTION * d[-1]
    k0 = float(d[early] @ f[early] / (d[early] @ d[early]))
    ksec = float(f[-1] / d[-1])
    kfit = float(d @ f / (d @ d))
    r2 = 1.0 - float(((f - kfit * d) ** 2).sum() / ((f - f.mean()) ** 2).sum())
    return {"k0_N_per_m": k0, "ksec_N_per_m": ksec, "ratio": ksec / k0, "r2": r2,
            "max_compression_m": float(d[-1])}


def unchanged_up_to(peaks: dict[float, float], tol: float) -> tuple[float, float | None]:
    """Largest speed up to which every peak is within ``tol`` of the 0 m/s peak, and the first
    speed that is not (None if all pass)."""
    ref = peaks[min(peaks)]
    last_ok = min(peaks)
    for speed in sorted(peaks):
        if abs(peaks[speed] / ref - 1.0) > tol:
            return last_ok, speed
        last_ok = speed
    return last_ok, None


def run(settings: Settings, out_dir: Path, progress=None) -> Section:
    stances: dict[float, dict] = {}

    def grid(speeds):
        for v in speeds:
            stances[v] = steady_stance(v, settings.speed_duration)

    step(progress, f"fig10/11 speeds ({len(settings.figure_speeds)} runs)",
         lambda: grid(settings.figure_speeds))
    step(progress, f"fig11 threshold speeds ({len(settings.threshold_speeds)} runs)",
         lambda: grid(settings.threshold_speeds))
    return step(progress, "fig10/11 threshold refinement and plots",
                lambda: _analyse(stances, settings, out_dir))


def _analyse(stances: dict, settings: Settings, out_dir: Path) -> Section:
    failed = [v for v, s in stances.items() if not s["ok"]]
    ok = {v: s for v, s in stances.items() if s["ok"]}
    peaks = {v: float(s["force_norm"].max()) for v, s in ok.items()}
    tol = settings.force_tolerance
    last_ok, first_bad = unchanged_up_to(peaks, tol)
    refine_runs = 0
    if first_bad is not None and settings.threshold_refine > 0:
        ref = peaks[min(peaks)]
        lo, hi = last_ok, first_bad
        while hi - lo > settings.threshold_refine:
            v = 0.5 * (lo + hi)
            st = steady_stance(v, settings.speed_duration)
            refine_runs += 1
            if st["ok"] and abs(st["force_norm"].max() / ref - 1.0) <= tol:
                lo = v
            else:
                hi = v
        last_ok = lo
    figure_speeds = [v for v in settings.figure_speeds if v in ok]
    stiff = {v: stiffness(ok[v]) for v in figure_speeds}
    v0, vmax = min(figure_speeds), max(figure_speeds)
    fz0 = ok[v0]["force"][:, 2]
    spread = 0.0
    for v in figure_speeds:
        fz = ok[v]["force"][:, 2]
        n = min(len(fz), len(fz0))
        spread = max(spread, float(np.abs(fz[:n] - fz0[:n]).max()))
    spread *= 100.0 / float(fz0.max())
    # the template's own F_z without the projection (29): identical across speeds
    direct = [steady_stance(v, settings.speed_duration, tracker="direct") for v in (v0, vmax)]
    spread_direct = float(np.abs(direct[1]["force"][:, 2] - direct[0]["force"][:, 2]).max()
                          / direct[0]["force"][:, 2].max() * 100.0)
    z_mid = ok[v0]["com_height_min"]
    stance_time = paper_controller().template.stance_time
    v_crit = 2.0 * math.sqrt(2.0) * z_mid / stance_time
    section = Section()
    section.details = {
        "speeds": sorted(ok), "failed_speeds": failed, "peak_leg_force_N": {f"{v:g}": peaks[v] for v in sorted(peaks)},
        "tolerance": tol, "first_speed_outside_tolerance": first_bad, "refine_runs": refine_runs,
        "stiffness": {f"{v:g}": s for v, s in stiff.items()},
        "fz_spread_percent": spread, "fz_spread_direct_percent": spread_direct,
        "elementary_threshold_mps": v_crit, "com_height_mid_stance_m": z_mid,
    }
    at_least = first_bad is None
    grow = {v: (peaks[v] / peaks[v0] - 1.0) * 100.0 for v in (10.0, 15.0) if v in peaks}
    grow_txt = ", ".join(f"{g:+.2f} % at {v:g} m/s" for v, g in grow.items())
    section.metrics["speed_force_unchanged_up_to_mps"] = metric(
        last_ok, 10.0, "m/s", "Fig. 11",
        f"largest speed up to which the peak |F_leg| of a steady stance stays within "
        f"{tol * 100:g} % of the 0 m/s peak (grid {min(peaks):g}-{max(peaks):g} m/s"
        + (f", refined to {settings.threshold_refine:g} m/s)" if settings.threshold_refine else ")"),
        ("At least this (every speed of the grid passes). " if at_least else "")
        + f"Peak change {grow_txt}. Ours is higher than the paper's 'about 10 m/s'. "
        "An elementary check agrees with ours: with F_z ~ 1 - 4 s^2 (s = (t_s - T_s/2)/T_s) and "
        "the force through the foot, |F| = F_z sqrt(1 + ((x - x_foot)/z)^2) keeps its mid-stance "
        f"maximum while v T_s / z_mid < 2 sqrt(2), i.e. v < {v_crit:.1f} m/s for z_mid = "
        f"{z_mid:.3f} m; the paper's 10 m/s may be read off its plot, where the top of |F_leg| "
        "already flattens.", at_least=at_least)
    r = {f"{v:g}": stiff[v]["ratio"] for v in (v0, vmax)}
    r2 = {f"{v:g}": stiff[v]["r2"] for v in (v0, vmax)}
    section.metrics["fig10_stiffness_ratio"] = metric(
        r, None, "-", "Fig. 10",
        "secant stiffness at maximum compression / initial tangent stiffness, at the slowest and "
        "fastest speed (1 = linear, < 1 degressive)",
        f"Paper: rather linear when slow, more and more degressive when fast. Ours: R^2 of a "
        f"linear fit {r2[f'{v0:g}']:.3f} at {v0:g} m/s, {r2[f'{vmax:g}']:.3f} at {vmax:g} m/s; "
        "the trend matches, but even the slowest stance is mildly degressive (F ~ t_s (T_s - t_s) "
        "while the compression slows towards mid-stance). Per speed (ratio / R^2): "
        + ", ".join(f"{v:g} m/s {stiff[v]['ratio']:.2f} / {stiff[v]['r2']:.3f}"
                    for v in figure_speeds[::max(1, len(figure_speeds) // 5)]
                    + ([vmax] if figure_speeds[::max(1, len(figure_speeds) // 5)][-1] != vmax else []))
        + ".")
    section.metrics["fig11_fz_spread_percent"] = metric(
        spread, 0.0, "%", "Fig. 11",
        "largest difference of F_z(t_s) between any speed and 0 m/s, in % of the peak F_z",
        "Paper: F_z equal for all speeds. With the projection (29) the closed loop changes the "
        "touch-down state slightly (and alternates between two nearly equal stances); with the "
        f"template's force applied unprojected the spread is {spread_direct:.1e} %.")
    section.figures.extend(plot(ok, settings, peaks, tol, last_ok, v_crit, out_dir))
    return section


def plot(stances: dict, settings: Settings, peaks: dict, tol: float, last_ok: float,
         v_crit: float, out_dir: Path) -> list[Path]:
    plt = setup_matplotlib()
    import matplotlib as mpl

    speeds = [v for v in settings.figure_speeds if v in stances]
    norm = mpl.colors.Normalize(min(speeds), max(speeds))
    cmap = mpl.colormaps["viridis"]

    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    for v in speeds:
        s = stances[v]
        ax.plot(s["compression"] * 100.0, s["force_norm"], color=cmap(norm(v)), lw=1.0)
    ax.set_xlabel("leg compression $l_{TD} - l$ [cm]")
    ax.set_ylabel("$|F_{leg}|$ [N]")
    ax.set_title("Fig. 10: leg force over leg compression, 0-15 m/s ($T_s$ = 0.15 s, no sway)")
    fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="running speed [m/s]")
    paths = [save_figure(fig, out_dir, "fig10_force_compression.png")]

    fig, axes = plt.subplots(2, 2, figsize=(10.0, 7.0))
    for v in speeds:
        s = stances[v]
        c = cmap(norm(v))
        t_ms = s["t_s"] * 1e3
        axes[0, 0].plot(t_ms, s["force_norm"], color=c, lw=1.0)
        axes[0, 1].plot(t_ms, s["force"][:, 2], color=c, lw=1.0)
        axes[1, 0].plot(t_ms, s["force"][:, 0], color=c, lw=1.0)
    axes[0, 0].set_ylabel("$|F_{leg}|$ [N]")
    axes[0, 1].set_ylabel("$F_{leg,z}$ [N]")
    axes[1, 0].set_ylabel("$F_{leg,x}$ [N]")
    for ax in (axes[0, 0], axes[0, 1], axes[1, 0]):
        ax.set_xlabel("time in stance $t_s$ [ms]")
    fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes[0, 1], label="speed [m/s]")
    ax = axes[1, 1]
    vs = sorted(peaks)
    ref = peaks[min(vs)]
    ax.plot(vs, [peaks[v] for v in vs], "o-", color="k", ms=3)
    ax.axhspan(ref * (1 - tol), ref * (1 + tol), color="tab:green", alpha=0.2,
               label=f"within {tol * 100:g} % of 0 m/s")
    ax.axvline(last_ok, color="tab:red", ls="--", lw=1.0, label=f"unchanged up to {last_ok:.1f} m/s")
    ax.axvline(10.0, color="0.5", ls=":", lw=1.0, label="paper: about 10 m/s")
    ax.axvline(v_crit, color="tab:blue", ls="-.", lw=1.0,
               label=f"elementary onset of growth {v_crit:.1f} m/s")
    ax.set_xlabel("running speed [m/s]")
    ax.set_ylabel("peak $|F_{leg}|$ [N]")
    ax.legend(loc="upper left")
    fig.suptitle("Fig. 11: leg force over stance time for 0-15 m/s (projection (29), no sway)")
    fig.tight_layout()
    paths.append(save_figure(fig, out_dir, "fig11_force_profiles.png"))
    return paths
