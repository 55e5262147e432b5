"""Benchmark figures beside references measured in the same process and run.

    python benchmarks/references.py [PASSES] [--quick] [--json]

``bid-wbc bench`` adds these figures to its own (when this file is beside the package, i.e. in
a checkout), and ``benchmarks/run_all.py`` prints them.  The machine's speed changes between
sessions (by 2.5-3.5x on the shared 2-core development VM), so each figure comes with a
reference timed in turn with it, pass by pass; the ratios are the comparable figures, the
absolute ones say what the machine did in that run.  Every figure is the median over the
passes of its per-pass value (a per-pass median for the ticks), and every ratio the median of
the per-pass ratios.

Point-mass loop (``pm_*``)
    The package's closed loop of the paper's robot (``simulate("paper", "default",
    tracker="projection")``: template, projection (29), point-mass plant, log) against
    ``benchmarks/reference_point_mass.py``, a plain-Python implementation of the paper's loop
    written for the benchmark, on the same scenario file (examples/scenarios/default.toml):
    ticks/s of each and ``pm_loop_over_reference``, how many times faster the package's loop
    runs.

Multibody tick (``mb_tick_*``)
    The whole-body control tick of biped3d (``MultibodyController.observe(q, v)`` +
    ``solve(FootCommand)``; the compiled tick when it is built, as ``mb_wbc_*_us``) replayed in
    order (warm starts as in the loop) on the ticks of two hop-in-place runs in MuJoCo
    (controllers biped3d_hop, two-foot hops, and biped3d, alternating hops; :func:`record_run`:
    the measured q, v and the applied torques from the run's log, the whole-body command
    recorded as the loop gave it), against

    * the floor, always: per tick one ``mujoco.mj_step`` (one control period: biped3d's MuJoCo
      step is the 1 ms control period) from the recorded state with the torques our tick
      commanded there, and one ``pinocchio.computeAllTerms`` on the recorded (q, v), on the
      same robots/biped3d model: what any whole-body controller in such a loop pays for its
      simulator and its rigid-body dynamics;
    * TSID's tick where ``tsid`` is importable (benchmarks/TSID.md): the formulation of
      ``benchmarks/tsid_compare.py`` (same robot, task set and problem size) on the same
      stance ticks, with the recorded stance legs, desired CoM force and swing references.

    Per kind of tick (single support, double support, flight; TSID: stance only): the medians
    [us] and the ratios ours / TSID and ours / floor.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
try:
    import bid_wbc  # noqa: F401
except ModuleNotFoundError:  # run from a checkout without installing
    sys.path.insert(0, str(HERE.parent))


def _load(name: str):
    """A module of this folder by path (the folder need not be on sys.path)."""
    module = sys.modules.get(f"_bench_{name}")
    if module is None:
        spec = importlib.util.spec_from_file_location(f"_bench_{name}", HERE / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    return module


def _median(values) -> float:
    return float(statistics.median(values))


# ---------------------------------------------------------------------- point-mass loop
def point_mass_loop(passes: int = 3, duration: float | None = None) -> dict:
    """The package's point-mass loop and the reference, ticks/s, in turn for ``passes``
    passes of the default scenario (``duration`` [s]: its first seconds; None: all 12 s)."""
    from bid_wbc.resources import resolve
    from bid_wbc.run import RunOptions, simulate
    from bid_wbc.scenario import load_scenario

    reference = _load("reference_point_mass")
    path = resolve("scenarios", "default")
    scenario = load_scenario(path)
    if duration is not None:
        scenario = scenario.with_overrides(duration=duration)
    ref_scenario = reference.load_scenario(path)
    ticks = scenario.n_ticks
    ours, theirs, ratios = [], [], []
    for _ in range(passes):
        start = time.perf_counter()
        result = simulate("paper", scenario, RunOptions(tracker="projection"))
        rate = result.summary["ticks"] / (time.perf_counter() - start)
        if result.summary["status"] != "ok":
            raise RuntimeError(f"the package's loop fell: {result.summary['reason']}")
        start = time.perf_counter()
        reference.run(ticks, ref_scenario)
        ref_rate = ticks / (time.perf_counter() - start)
        ours.append(rate)
        theirs.append(ref_rate)
        ratios.append(rate / ref_rate)
    return {"pm_loop_ticks_per_s": _median(ours), "pm_reference_ticks_per_s": _median(theirs),
            "pm_loop_over_reference": _median(ratios), "pm_ticks": ticks, "pm_passes": passes}


# ---------------------------------------------------------------------- multibody tick
KINDS = {1: "single", 2: "double", 0: "flight"}
"""Number of stance legs of a tick -> its kind."""
DT = 1e-3
"""Control period of the multibody runs [s] (biped3d's MuJoCo step: one mj_step per tick)."""


def record_run(controller_name: str, gait: str, duration: float) -> list[tuple]:
    """``(q, v, FootCommand, tau)`` of every tick of a ``duration`` [s] hop-in-place run of
    biped3d: the measured state the tick's controller saw and the torques the plant applied
    (the log's ``q``, ``v``, ``tau``), and the command the whole-body QP got (recorded)."""
    import copy

    from bid_wbc.bench import MULTIBODY_ROBOT
    from bid_wbc.run import RunOptions, simulate
    from bid_wbc.scenario import JoystickSchedule, Scenario
    from bid_wbc.wbc.multibody import MultibodyController

    commands = []
    solve = MultibodyController.solve

    def recording_solve(self, command):
        commands.append(copy.deepcopy(command))
        return solve(self, command)

    scenario = Scenario(duration=duration, dt=DT,
                        joystick=JoystickSchedule.constant(0.0, 0.0, 0.0), name="hop_in_place")
    MultibodyController.solve = recording_solve
    try:
        result = simulate(controller_name, scenario, RunOptions(robot=MULTIBODY_ROBOT, gait=gait))
    finally:
        MultibodyController.solve = solve
    log = result.log
    if result.summary["status"] != "ok" or len(commands) != len(log["t"]):
        raise RuntimeError(f"benchmark run ({controller_name}, {gait}): "
                           f"{result.summary.get('reason') or 'ticks and commands differ'}")
    return [(log["q"][k].copy(), log["v"][k].copy(), commands[k], log["tau"][k].copy())
            for k in range(len(commands))]


def _tsid_module():
    """benchmarks/tsid_compare.py when ``tsid`` imports, else None."""
    try:
        import tsid  # noqa: F401
    except ImportError:
        return None
    return _load("tsid_compare")


class _Replay:
    """One recorded run: our controller with that run's settings, its ticks, the floor's
    MuJoCo states and torques, TSID's commands (stance ticks) when TSID is there."""

    def __init__(self, controller_name: str, gait: str, duration: float, robot, tsid_compare):
        from dataclasses import replace

        import mujoco  # noqa: F401  (the floor needs it: fail here, not mid-pass)

        from bid_wbc.assembly import wbc_settings
        from bid_wbc.config import load_controller
        from bid_wbc.sim.mujoco_plant import MujocoPlant
        from bid_wbc.wbc import compiled
        from bid_wbc.wbc.multibody import MultibodyController

        controller = load_controller(controller_name)
        settings = wbc_settings(controller, False)
        self.compiled = compiled.AVAILABLE
        self.wbc = MultibodyController(robot, replace(settings, compiled=self.compiled),
                                       controller.template.gravity)
        recorded = record_run(controller_name, gait, duration)
        self.ticks = [(q, v, command) for q, v, command, _ in recorded]
        self.taus = [tau for _, _, _, tau in recorded]
        self.kinds = [len(command.stance_legs) for _, _, command in self.ticks]
        for q, v, command in self.ticks:   # warm-up pass: warm starts as in the loop
            self.wbc.observe(q, v)
            self.wbc.solve(command)
        q0, v0 = self.ticks[0][0], self.ticks[0][1]
        self.plant = MujocoPlant(robot, DT, q0, v0)
        to_mujoco = self.plant.state_map.to_mujoco
        self.mj_states = [tuple(np.array(a) for a in to_mujoco(q, v)) for q, v, _ in self.ticks]
        self.pin_model = robot.model
        self.pin_data = robot.model.createData()
        self.tsid = None
        if tsid_compare is not None:
            theirs = tsid_compare.Tsid(robot, settings, self.wbc.torso_frame,
                                       controller.template.gravity)
            commands = []
            for q, v, command in self.ticks:
                if not command.stance_legs:
                    continue
                state = {"q": q, "v": v, "stance_legs": tuple(command.stance_legs),
                         "f_com_des": np.asarray(command.f_com_des, float),
                         "swing": dict(command.swing)}
                commands.append((len(command.stance_legs), state, theirs.command(state)))
            for _, state, cmd in commands:   # warm-up (solver set-up)
                theirs.tick(state, cmd)
            self.tsid = (theirs, commands)

    def time_ours(self, times: dict, failures: list) -> None:
        from bid_wbc.wbc.controller import QpStatus

        observe, solve, clock = self.wbc.observe, self.wbc.solve, time.perf_counter
        for (q, v, command), kind in zip(self.ticks, self.kinds):
            start = clock()
            observe(q, v)
            result = solve(command)
            times[kind].append((clock() - start) * 1e6)
            failures[0] += result.status == QpStatus.FALLBACK

    def time_floor(self, times: dict) -> None:
        import mujoco
        import pinocchio as pin

        model, data, substeps = self.plant.model, self.plant.data, self.plant.substeps
        qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
        step, all_terms = mujoco.mj_step, pin.computeAllTerms
        pin_model, pin_data, clock = self.pin_model, self.pin_data, time.perf_counter
        for (q, v, _), (mj_q, mj_v), tau, kind in zip(self.ticks, self.mj_states, self.taus,
                                                     self.kinds):
            start = clock()
            qpos[:] = mj_q
            qvel[:] = mj_v
            ctrl[:] = tau
            for _ in range(substeps):
                step(model, data)
            all_terms(pin_model, pin_data, q, v)
            times[kind].append((clock() - start) * 1e6)

    def time_tsid(self, times: dict, failures: list) -> None:
        theirs, commands = self.tsid
        prepare, solve, clock = theirs.prepare, theirs.solve, time.perf_counter
        for kind, state, cmd in commands:
            start = clock()
            sol = solve(cmd, prepare(state, cmd))
            times[kind].append((clock() - start) * 1e6)
            failures[0] += sol.status != 0


def multibody_tick(passes: int = 3, duration: float = 2.0) -> dict:
    """Our whole-body tick of biped3d against the floor and (where importable) TSID's, in turn
    pass by pass over the ticks of two ``duration`` [s] hop-in-place runs (module docstring)."""
    from bid_wbc.bench import MULTIBODY_ROBOT, MULTIBODY_RUNS
    from bid_wbc.robot import load_robot

    robot = load_robot(MULTIBODY_ROBOT)
    tsid_compare = _tsid_module()
    replays = [_Replay(name, gait, duration, robot, tsid_compare) for name, gait in MULTIBODY_RUNS]
    with_tsid = tsid_compare is not None
    per_pass = {key: [] for key in ("ours", "floor", "tsid")}
    failures = {"ours": [0], "tsid": [0]}
    for _ in range(passes):
        times = {who: {kind: [] for kind in KINDS} for who in per_pass}
        for replay in replays:
            replay.time_ours(times["ours"], failures["ours"])
        for replay in replays:
            replay.time_floor(times["floor"])
        if with_tsid:
            for replay in replays:
                replay.time_tsid(times["tsid"], failures["tsid"])
        for who, kinds in times.items():
            per_pass[who].append({kind: _median(t) for kind, t in kinds.items() if t})
    out = {"mb_tick_compiled": replays[0].compiled, "mb_tick_passes": passes,
           "mb_tick_tsid": with_tsid,
           "mb_tick_samples": sum(len(r.ticks) for r in replays)}
    for kind, name in KINDS.items():
        ours = [p[kind] for p in per_pass["ours"]]
        floor = [p[kind] for p in per_pass["floor"]]
        out[f"mb_tick_{name}_us"] = _median(ours)
        out[f"mb_tick_floor_{name}_us"] = _median(floor)
        out[f"mb_tick_{name}_over_floor"] = _median(a / b for a, b in zip(ours, floor))
        if with_tsid and kind in (1, 2):
            tsid = [p[kind] for p in per_pass["tsid"]]
            out[f"mb_tick_tsid_{name}_us"] = _median(tsid)
            out[f"mb_tick_{name}_over_tsid"] = _median(a / b for a, b in zip(ours, tsid))
    out["mb_tick_fallbacks"] = failures["ours"][0]
    if with_tsid:
        out["mb_tick_tsid_failures"] = failures["tsid"][0]
    return out


# ---------------------------------------------------------------------- both
def run_references(passes: int = 3, quick: bool = False) -> dict:
    """Every figure of this module (``quick``: one pass of short runs, for the tests)."""
    if quick:
        passes = 1
    results = point_mass_loop(passes, 2.0 if quick else None)
    try:
        results.update(multibody_tick(passes, 0.6 if quick else 2.0))
    except ImportError as exc:  # MuJoCo or Pinocchio missing from a broken install
        results["mb_tick_error"] = str(exc)
    return results


def summary_lines(results: dict) -> list[str]:
    """The ratios with their absolute figures, one line each (what ``bid-wbc bench`` and
    run_all.py print)."""
    lines = []
    if "pm_loop_over_reference" in results:
        lines.append(
            f"point-mass loop: ours {results['pm_loop_ticks_per_s']:,.0f} ticks/s, reference "
            f"{results['pm_reference_ticks_per_s']:,.0f} ticks/s: ours "
            f"{results['pm_loop_over_reference']:.1f}x faster")
    if "mb_tick_single_us" in results:
        path = "compiled" if results["mb_tick_compiled"] else "Python path"
        for name in KINDS.values():
            text = (f"biped3d tick, {name:>6}: ours ({path}) "
                    f"{results[f'mb_tick_{name}_us']:,.0f} us")
            if f"mb_tick_{name}_over_tsid" in results:
                text += (f", TSID {results[f'mb_tick_tsid_{name}_us']:,.0f} us "
                         f"(ours / TSID {results[f'mb_tick_{name}_over_tsid']:.2f})")
            text += (f", floor {results[f'mb_tick_floor_{name}_us']:,.0f} us "
                     f"(ours / floor {results[f'mb_tick_{name}_over_floor']:.2f})")
            lines.append(text)
        if not results["mb_tick_tsid"]:
            lines.append("TSID not importable in this Python: no TSID figures "
                         "(benchmarks/TSID.md)")
    if "mb_loop_over_floor" in results:  # bid_wbc.bench.run_benchmarks's closed loop
        path = "compiled tick" if results.get("mb_compiled") else "Python path"
        lines.append(
            f"biped3d closed loop: ours ({path}) {results['mb_loop_ticks_per_s']:,.0f} ticks/s, "
            f"Python path {results['mb_loop_python_ticks_per_s']:,.0f} ticks/s, floor "
            f"{results['mb_floor_ticks_per_s']:,.0f} ticks/s: "
            f"{100 * results['mb_loop_over_floor']:.1f} % / "
            f"{100 * results['mb_loop_python_over_floor']:.1f} % of the floor")
    passes = results.get("pm_passes", results.get("mb_tick_passes"))
    if passes is not None:
        lines.append(f"(medians over {passes} pass{'es' if passes != 1 else ''}, each "
                     "figure and its reference timed in turn in this process)")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("passes", nargs="?", type=int, default=3, help="passes (default 3)")
    parser.add_argument("--quick", action="store_true", help="one pass of short runs")
    parser.add_argument("--json", action="store_true", help="print a JSON dict")
    args = parser.parse_args(argv)
    if args.passes < 1:
        parser.error("PASSES must be >= 1")
    results = run_references(args.passes, args.quick)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        print("\n".join(summary_lines(results)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
