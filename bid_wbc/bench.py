"""Benchmarks behind ``bid-wbc bench``: planner replan, QP solve and closed-loop speed, for the
paper's point mass and for the multibody biped ``robots/biped3d`` in MuJoCo.

All figures are medians over repeated measurements on one core (the loop is single-threaded).
The multibody figures come with references measured in the same process and run, interleaved
pass by pass so that the machine's drift affects both alike: the whole-body tick of the
compiled path (:mod:`bid_wbc.wbc.compiled`) against the Python path's and, where TSID is
installed (benchmarks/TSID.md), TSID's; the closed loop against its floor, MuJoCo and Pinocchio
alone (one ``mj_step`` and one ``computeAllTerms`` per tick on the loop's own motion).
"""
from __future__ import annotations

import copy
import statistics
import time
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from .config import load_controller
from .run import RunOptions, simulate
from .scenario import load_scenario
from .template import BidPlanner, Joystick


def _flight_planner() -> tuple[BidPlanner, np.ndarray, np.ndarray]:
    params = load_controller("paper").template
    joystick = Joystick()
    joystick.command((2.0, 0.0), 0.3)
    planner = BidPlanner(params, 1e-3, joystick)
    return planner, np.array([0.0, 0.0, 1.08]), np.array([2.0, 0.1, 0.5])  # ascending flight


def _median_us(call, samples: int, batch: int) -> float:
    times = []
    for _ in range(max(samples // batch, 5)):
        start = time.perf_counter()
        for _ in range(batch):
            call()
        times.append((time.perf_counter() - start) / batch * 1e6)
    return statistics.median(times)


def bench_replan(samples: int = 2000, batch: int = 20) -> float:
    """Median time [us] of one flight-tick replan (:meth:`BidPlanner.replan_flight`):
    touch-down prediction and both previewed stances (vertical, x and y with force focusing)."""
    planner, pos, vel = _flight_planner()

    def replan():
        planner._plans.clear()  # the same state each call: time the planning, not the kept plans
        planner.replan_flight(0.0, pos, vel)
    return _median_us(replan, samples, batch)


def bench_planner_step(samples: int = 2000, batch: int = 20) -> float:
    """Median time [us] of a whole flight tick of the template (:meth:`BidPlanner.step`): the
    replan plus phase machine, swing-foot references and the output."""
    planner, pos, vel = _flight_planner()

    def tick():
        planner.machine.flight_ticks = 0
        planner._plans.clear()  # as in a flight tick of the loop, where no kept plan fits
        planner.step(0.0, pos, vel)
    return _median_us(tick, samples, batch)


def bench_loop(tracker: str, repeats: int = 3, duration: float | None = None) -> float:
    """Median closed-loop speed [ticks/s] of the default 12 s scenario with ``tracker``."""
    scenario = load_scenario("default")
    if duration is not None:
        scenario = scenario.with_overrides(duration=duration)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = simulate("paper", scenario, RunOptions(tracker=tracker))
        rates.append(result.summary["ticks"] / (time.perf_counter() - start))
    return statistics.median(rates)


def bench_qp(samples: int = 2000) -> float:
    """Median time [us] of one QP update + solve on a stance tick (see benchmarks/bench_qp.py)."""
    from .wbc.benchmark import qp_solve_times

    return statistics.median(qp_solve_times(samples))


MULTIBODY_ROBOT = "biped3d"
#: (controller, gait) of the multibody runs: two-foot hopping, alternating single-leg hops
MULTIBODY_RUNS = (("biped3d_hop", "two_feet"), ("biped3d", "alternating"))


def _hop_scenario(duration: float):
    from .scenario import JoystickSchedule, Scenario

    return Scenario(duration=duration, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                    name="hop_in_place")


@contextmanager
def _recorded_wbc_ticks(ticks: list):
    """While active, every ``MultibodyController.solve`` appends ``(q, v, command)``: the state
    its robot state was last updated with (by the loop's estimator, or ``observe``) and the
    command (copies)."""
    from .wbc.multibody import MultibodyController as cls

    solve = cls.solve

    def recording_solve(self, command):
        ticks.append((self.state.q.copy(), self.state.v.copy(), copy.deepcopy(command)))
        return solve(self, command)

    cls.solve = recording_solve
    try:
        yield
    finally:
        cls.solve = solve


def multibody_states(controller: str, gait: str, duration: float = 2.0) -> list[tuple]:
    """``(q, v, FootCommand)`` of every tick of a hop-in-place run of biped3d with
    ``controller`` and ``gait`` (``duration`` [s]), in the order they ran."""
    ticks: list = []
    with _recorded_wbc_ticks(ticks):
        result = simulate(controller, _hop_scenario(duration),
                          RunOptions(robot=MULTIBODY_ROBOT, gait=gait))
    if result.summary["status"] != "ok":
        raise RuntimeError(f"benchmark run ({controller}, {gait}) fell: "
                           f"{result.summary['reason']}")
    return ticks


def bench_multibody_tick(samples: int = 300, duration: float = 2.0) -> dict:
    """Whole-body control tick of biped3d [us]: the Pinocchio update
    ``MultibodyController.observe(q, v)`` + the QP ``solve(FootCommand)``, on the states and
    commands of real runs (:data:`MULTIBODY_RUNS`, :func:`multibody_states`), each replayed in
    order on a controller with that run's settings (warm starts as in the loop) until each kind
    of tick has ``samples`` ticks.

    Both paths are timed, pass by pass in turn: the compiled tick (when it is available) and the
    Python path (the reference).  Returns medians for single support (one foot in stance), double
    support (two feet) and flight, and ``p99_us``: the 99th percentile over all the timed stance
    ticks, for the default path (compiled when available), and the same with ``python_``.
    """
    from .config import load_controller
    from .assembly import wbc_settings
    from .robot import load_robot
    from .wbc import compiled
    from .wbc.multibody import MultibodyController

    robot = load_robot(MULTIBODY_ROBOT)
    paths = {"python": False}
    if compiled.AVAILABLE:
        paths["compiled"] = True
    replays = {path: [] for path in paths}
    for name, gait in MULTIBODY_RUNS:
        controller = load_controller(name)
        settings = wbc_settings(controller, False)
        ticks = multibody_states(name, gait, duration)
        for path, flag in paths.items():
            wbc = MultibodyController(robot, replace(settings, compiled=flag),
                                      controller.template.gravity)
            replays[path].append((wbc, ticks))
    clock = time.perf_counter
    times = {path: {0: [], 1: [], 2: []} for path in paths}
    for path in paths:
        for wbc, ticks in replays[path]:
            for q, v, command in ticks[:50]:  # warm up (builders, caches)
                wbc.observe(q, v)
                wbc.solve(command)
    while min(len(t) for t in times["python"].values()) < samples:
        for path in paths:  # one pass of each path in turn
            kinds = times[path]
            for wbc, ticks in replays[path]:
                observe, solve = wbc.observe, wbc.solve
                for q, v, command in ticks:
                    start = clock()
                    observe(q, v)
                    solve(command)
                    kinds[len(command.stance_legs)].append((clock() - start) * 1e6)
    out = {}
    for path in paths:
        kinds = times[path]
        prefix = "python_" if path == "python" else ""
        out[prefix + "single_us"] = statistics.median(kinds[1])
        out[prefix + "double_us"] = statistics.median(kinds[2])
        out[prefix + "flight_us"] = statistics.median(kinds[0])
        out[prefix + "p99_us"] = float(np.percentile(kinds[1] + kinds[2], 99.0))
    if "compiled" not in paths:  # the default path is the Python one
        out.update({key[len("python_"):]: value for key, value in list(out.items())})
    out["compiled"] = "compiled" in paths
    return out


def bench_tsid_tick(repeats: int = 3) -> dict | None:
    """TSID's tick and ours on the same states, robot and task set [us] (single and double
    support; ``benchmarks/tsid_compare.py``), or None when TSID is not installed (it is not a
    dependency: benchmarks/TSID.md builds it in a venv of its own) or the script is not beside
    the package (an installed wheel)."""
    try:
        import tsid  # noqa: F401
    except ImportError:
        return None
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "tsid_compare.py"
    if not script.exists():
        return None
    spec = importlib.util.spec_from_file_location("tsid_compare", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from .robot import load_robot

    robot = load_robot(module.ROBOT)
    out = {}
    for support in ("single", "double"):
        row = module.compare(support, repeats, robot)
        out[f"{support}_us"] = row["tsid_us"]
        out[f"ours_{support}_us"] = row["ours_us"]
    return out


def _multibody_controller(compiled: bool):
    """The closed loop's controller (:data:`MULTIBODY_RUNS`' first) on the compiled tick or the
    Python path (``[wbc] compiled``)."""
    name, gait = MULTIBODY_RUNS[0]
    controller = load_controller(name)
    return replace(controller, wbc={**controller.wbc, "compiled": compiled}), gait


def _time_loop(controller, gait: str, duration: float) -> tuple[float, dict]:
    """One closed-loop run of biped3d hopping in place: ticks/s and its log."""
    start = time.perf_counter()
    result = simulate(controller, _hop_scenario(duration),
                      RunOptions(robot=MULTIBODY_ROBOT, gait=gait))
    return result.summary["ticks"] / (time.perf_counter() - start), result.log


def bench_multibody_floor(repeats: int = 3, duration: float = 2.0) -> dict:
    """The multibody loop against its floor [ticks/s]: the closed loop of
    :func:`bench_multibody_loop` on the compiled tick (where it is built, else the Python
    path), the same loop on the Python path, and MuJoCo + Pinocchio alone on the compiled
    loop's motion (its torques replayed open loop from its initial state: one control period of
    ``mj_step`` and one ``pinocchio.computeAllTerms`` on the measured state per tick, nothing
    else), in turn, pass by pass.

    Returns ``loop_ticks_per_s``, ``python_loop_ticks_per_s``, ``floor_ticks_per_s`` (medians),
    ``loop_over_floor``, ``python_loop_over_floor`` (medians of the per-pass ratios) and
    ``compiled`` (whether the first loop ran the compiled tick)."""
    import mujoco
    import pinocchio as pin

    from .robot import load_robot
    from .sim.mujoco_plant import MujocoPlant
    from .wbc import compiled

    fast, gait = _multibody_controller(compiled.AVAILABLE)
    python, _ = _multibody_controller(False)
    robot = load_robot(MULTIBODY_ROBOT)
    loop, python_loop, floor = [], [], []
    for _ in range(repeats):
        rate, log = _time_loop(fast, gait, duration)
        loop.append(rate)
        python_loop.append(_time_loop(python, gait, duration)[0])
        taus = np.array(log["tau"])
        plant = MujocoPlant(robot, float(log["t"][1] - log["t"][0]), log["q"][0], log["v"][0])
        model, data, ctrl = plant.model, plant.data, plant._ctrl
        qpos, qvel, to_pinocchio = data.qpos, data.qvel, plant.state_map.to_pinocchio
        pin_model = robot.model
        pin_data = pin_model.createData()
        q, v = np.zeros(robot.nq), np.zeros(robot.nv)
        step, all_terms, substeps = mujoco.mj_step, pin.computeAllTerms, plant.substeps
        start = time.perf_counter()
        for tau in taus:
            to_pinocchio(qpos, qvel, q, v)
            all_terms(pin_model, pin_data, q, v)
            ctrl[:] = tau
            for _ in range(substeps):
                step(model, data)
        floor.append(len(taus) / (time.perf_counter() - start))
    return {"loop_ticks_per_s": statistics.median(loop),
            "python_loop_ticks_per_s": statistics.median(python_loop),
            "floor_ticks_per_s": statistics.median(floor),
            "loop_over_floor": statistics.median(a / b for a, b in zip(loop, floor)),
            "python_loop_over_floor": statistics.median(a / b for a, b in zip(python_loop, floor)),
            "compiled": compiled.AVAILABLE}


def bench_multibody_loop(repeats: int = 3, duration: float = 2.0) -> float:
    """Median closed-loop speed [ticks/s] of biped3d hopping in place on both feet in MuJoCo
    (controller biped3d_hop; template + Pinocchio + QP + MuJoCo + log), ``duration`` [s] runs,
    on the compiled tick where it is built."""
    from .wbc import compiled

    controller, gait = _multibody_controller(compiled.AVAILABLE)
    return statistics.median(_time_loop(controller, gait, duration)[0] for _ in range(repeats))


def run_benchmarks(quick: bool = False) -> dict:
    """All benchmark figures as a dict (``bid-wbc bench --json``)."""
    repeats = 1 if quick else 3
    duration = 2.0 if quick else None
    results = {
        "replan_us": bench_replan(200 if quick else 4000),
        "planner_step_us": bench_planner_step(200 if quick else 4000),
        "loop_ticks_per_s": bench_loop("projection", repeats, duration),
    }
    try:
        results["qp_us"] = bench_qp(200 if quick else 4000)
        results["loop_qp_ticks_per_s"] = bench_loop("qp", repeats, duration)
    except ImportError as exc:  # the QP layer is optional at import time only in broken installs
        results["qp_error"] = str(exc)
    try:
        tick = bench_multibody_tick(50 if quick else 300, 0.6 if quick else 2.0)
        results["mb_compiled"] = tick["compiled"]
        for key in ("single", "double", "flight", "p99"):
            results[f"mb_wbc_{key}_us"] = tick[f"{key}_us"]
            results[f"mb_wbc_{key}_python_us"] = tick[f"python_{key}_us"]
            results[f"mb_wbc_{key}_python_over_ours"] = tick[f"python_{key}_us"] / tick[f"{key}_us"]
        floor = bench_multibody_floor(repeats, 0.6 if quick else 2.0)
        results["mb_loop_ticks_per_s"] = floor["loop_ticks_per_s"]
        results["mb_loop_python_ticks_per_s"] = floor["python_loop_ticks_per_s"]
        results["mb_floor_ticks_per_s"] = floor["floor_ticks_per_s"]
        results["mb_loop_over_floor"] = floor["loop_over_floor"]
        results["mb_loop_python_over_floor"] = floor["python_loop_over_floor"]
        theirs = bench_tsid_tick(1 if quick else 3)
        if theirs is not None:
            for key in ("single", "double"):
                results[f"mb_tsid_{key}_us"] = theirs[f"{key}_us"]
                results[f"mb_tsid_{key}_ours_us"] = theirs[f"ours_{key}_us"]
                results[f"mb_wbc_{key}_over_tsid"] = theirs[f"ours_{key}_us"] / theirs[f"{key}_us"]
    except ImportError as exc:  # MuJoCo missing from a broken install
        results["multibody_error"] = str(exc)
    results["paper_matlab_ticks_per_s"] = 1000.0
    return results
