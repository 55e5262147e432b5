"""Figures and numbers of the template on terrain (``bid-wbc reproduce --terrain``).

>>> from bid_wbc.reproduce.terrain import terrain_figures
>>> results = terrain_figures("out/terrain", docs_dir="docs")    # about a minute

Runs the three terrain scenarios (``stairs_up_down``, ``stepping_stones``, ``box_jump``) and the
floor fault (+-5 cm from the 5th touch-down on, the ``fig7_accelerate`` joystick) on the paper's
point mass with the projection (29), and measures from the logs and the terrain geometry
(never from the planner's own predictions): the stance feet (distance to the nearest edge, to
the stone centre), each flight's apex against Delta z_apex,des above the higher of the two
grounds it joins.  Writes ``out_dir/terrain_*.png`` (side views of the CoM and the feet over the
ground; a top view of the footholds on the stones) and ``out_dir/terrain.json``; with
``docs_dir`` also copies the figures to ``docs_dir/img/terrain/``.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from ..run import RunOptions, simulate
from ..scenario import load_scenario
from ..sim.faults import Faults

SCENARIOS = ("stairs_up_down", "stepping_stones", "box_jump")
APEX_FROM_STEP = 1  # the apex check starts at the 2nd step (the first flight is the drop-in)


def stance_starts(log) -> np.ndarray:
    """Ticks at which a stance starts."""
    leg = log["stance_leg"]
    return np.flatnonzero((leg[1:] >= 0) & (leg[:-1] < 0)) + 1


def measure(log, terrain, apex_height: float) -> dict:
    """Numbers of one terrain run from its log (module docstring)."""
    leg, z = log["stance_leg"], log["com_pos"][:, 2]
    starts = stance_starts(log)
    feet = np.array([log["foot_pos"][k, leg[k]] for k in starts])
    edge = [terrain.edge_distance(f[0], f[1]) for f in feet]
    apex_errors = []
    for i in range(APEX_FROM_STEP, len(starts) - 1):
        flight = np.flatnonzero(leg[starts[i]:starts[i + 1]] < 0) + starts[i]
        planned = apex_height + max(feet[i, 2], feet[i + 1, 2])
        apex_errors.append(float(z[flight].max() - planned))
    out = {"steps": int(len(feet)),
           "min_edge_distance_m": float(np.min(edge)) if len(edge) else None,
           "max_apex_error_mm": 1e3 * float(np.max(np.abs(apex_errors)))
           if apex_errors and terrain.kind != "stones" else None,  # stones: apex set per gap
           "ground_error_m": float(max(abs(f[2] - terrain.height(f[0], f[1])) for f in feet))}
    if terrain.kind == "stones":
        off = [min(np.hypot(f[0] - s.centre[0], f[1] - s.centre[1]) for s in terrain.patches)
               for f in feet]
        out["max_foot_to_centre_m"] = float(np.max(off))
        out["stones"] = len(terrain.patches)
    return out


def _ground_profile(terrain, x: np.ndarray, y: float = 0.0) -> np.ndarray:
    return np.array([terrain.height(float(v), y) for v in x])


def _side_view(ax, log, terrain, title: str) -> None:
    x = log["com_pos"][:, 0]
    starts = stance_starts(log)
    leg = log["stance_leg"]
    feet = np.array([log["foot_pos"][k, leg[k]] for k in starts])
    grid = np.linspace(x.min() - 0.5, x.max() + 0.5, 4000)
    if terrain.kind == "stones":
        ax.axhline(terrain.floor, color="0.6", lw=0.8, ls=":", label="void")
        for s in terrain.patches:
            ax.fill_between([s.centre[0] - s.radius, s.centre[0] + s.radius],
                            terrain.floor, s.height, color="0.75", lw=0)
        ax.set_ylim(-0.3, None)
    else:
        profile = _ground_profile(terrain, grid)
        ax.fill_between(grid, profile.min() - 0.1, profile, step=None, color="0.8", lw=0)
        ax.plot(grid, profile, color="0.4", lw=0.8, label="ground")
    ax.plot(x, log["com_pos"][:, 2], color="tab:blue", lw=1.0, label="CoM")
    ax.plot(feet[:, 0], feet[:, 2], "v", color="tab:red", ms=4, label="stance feet")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7)


def _top_view(axes, log, terrain) -> None:
    """The footholds on the stones from above, the path cut into ``len(axes)`` pieces."""
    from matplotlib.patches import Circle

    starts = stance_starts(log)
    leg = log["stance_leg"]
    feet = np.array([log["foot_pos"][k, leg[k]] for k in starts])
    xs = [s.centre[0] for s in terrain.patches]
    edges = np.linspace(min(xs) - 0.3, max(xs) + 0.3, len(axes) + 1)
    for ax, x0, x1 in zip(axes, edges[:-1], edges[1:]):
        for s in terrain.patches:
            ax.add_patch(Circle(s.centre, s.radius, color="0.75"))
            ax.add_patch(Circle(s.centre, max(s.radius - terrain.margin, 0.0), fill=False,
                                ls=":", color="0.5", lw=0.6))
        ax.plot(log["com_pos"][:, 0], log["com_pos"][:, 1], color="tab:blue", lw=0.8,
                label="CoM")
        for side, colour, name in ((0, "tab:red", "left foot"), (1, "tab:green", "right foot")):
            mine = leg[starts] == side
            ax.plot(feet[mine, 0], feet[mine, 1], "x", color=colour, ms=5, label=name)
        ax.set_xlim(x0, x1)
        ax.set_ylim(-0.3, 0.3)
        ax.set_aspect("equal")
        ax.set_ylabel("y [m]")
    axes[-1].set_xlabel("x [m]")
    axes[0].set_title("stepping stones from above (dotted: the margin inside the rim)")
    axes[0].legend(loc="upper right", fontsize=7, ncol=3)


def terrain_figures(out_dir: str | Path, docs_dir: str | Path | None = None,
                    quick: bool = False) -> dict:
    """Run the terrain scenarios and the floor fault, write the figures and ``terrain.json``
    (module docstring); ``quick``: the first seconds of each run only (for tests)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    options = RunOptions(tracker="projection")
    results: dict = {"scenarios": {}, "floor_fault": {}}
    figures = []
    for name in SCENARIOS:
        scenario = load_scenario(name)
        if quick:
            scenario = scenario.with_overrides(duration=min(scenario.duration, 3.0))
        result = simulate("paper", scenario, options)
        log, terrain = result.log, scenario.terrain
        entry = {"status": result.summary["status"], "reason": result.summary["reason"]}
        entry.update(measure(log, terrain, 1.1))
        results["scenarios"][name] = entry
        fig, ax = plt.subplots(figsize=(10, 3.2))
        _side_view(ax, log, terrain, f"{name}: CoM and stance feet over the ground (side)")
        fig.tight_layout()
        figures.append(f"terrain_{name}_side.png")
        fig.savefig(out / figures[-1], dpi=110)
        plt.close(fig)
        if terrain.kind == "stones":
            fig, axes = plt.subplots(4, 1, figsize=(10, 6.4))
            _top_view(axes, log, terrain)
            fig.tight_layout()
            figures.append(f"terrain_{name}_top.png")
            fig.savefig(out / figures[-1], dpi=110)
            plt.close(fig)
    fig, ax = plt.subplots(figsize=(10, 3.0))
    base = load_scenario("fig7_accelerate").with_overrides(duration=3.0 if quick else 6.0)
    for dz, colour in ((0.05, "tab:orange"), (-0.05, "tab:purple")):
        faults = Faults(floor_height=dz, floor_step=5)
        result = simulate("paper", base, RunOptions(tracker="projection", faults=faults))
        log = result.log
        starts = stance_starts(log)
        feet = np.array([log["foot_pos"][k, log["stance_leg"][k]] for k in starts])
        results["floor_fault"][f"{dz:+.2f}"] = {
            "status": result.summary["status"], "reason": result.summary["reason"],
            "foot_heights_m": [round(float(h), 6) for h in feet[:, 2]]}
        ax.plot(log["t"], log["com_pos"][:, 2], color=colour, lw=0.9,
                label=f"CoM, floor {dz * 100:+.0f} cm from touch-down 5")
        ax.plot(log["t"][starts], feet[:, 2], "v", color=colour, ms=4)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("z [m]")
    ax.set_title("unexpected floor change: CoM height and stance feet (triangles)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    figures.append("terrain_floor_fault.png")
    fig.savefig(out / figures[-1], dpi=110)
    plt.close(fig)
    results["figures"] = figures
    results["quick"] = quick
    (out / "terrain.json").write_text(json.dumps(results, indent=2) + "\n")
    if docs_dir is not None:
        images = Path(docs_dir) / "img" / "terrain"
        images.mkdir(parents=True, exist_ok=True)
        for name in figures:
            shutil.copyfile(out / name, images / name)
    return results
