"""Bit-identity check of the closed loop for refactoring and performance work.

    python benchmarks/check_logs.py save DIR      # on the reference code (e.g. branch main)
    python benchmarks/check_logs.py compare DIR   # on the changed code: exit 1 if a log differs
    python benchmarks/check_logs.py record DIR    # QP assembly: reference problems of each tick
    python benchmarks/check_logs.py replay DIR    # ... rebuilt by the changed code, compared
    ... --compiled off | on                       # the Python whole-body tick / the compiled one

The runs (:func:`runs`): the paper's point mass with each tracker (QP, projection (29), direct),
with fault models, on terrain and with a blind floor change, the Raibert baseline; biped3d
hopping (two-foot and alternating) and running from standing at 2 m/s; the G1 and Bolt hopping.
A run is a function of its inputs (tests/test_reproducible.py), so ``compare`` asks for every
log array and the summary to be the reference's, bit for bit.  ``record`` / ``replay`` check
the QP (H, g, A, b, C, l, u) that the whole-body controller builds for the recorded ``(q, v,
FootCommand)`` of every tick of the multibody runs.
"""
from __future__ import annotations

import copy
import hashlib
import json
import pickle
import sys
from pathlib import Path

import numpy as np

from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario, load_scenario


def _hop(duration: float) -> Scenario:
    return Scenario(duration=duration, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                    name="hop_in_place")


def runs() -> dict:
    """name -> (controller, scenario, options) of every checked run."""
    from bid_wbc.sim.faults import Faults

    ramp = JoystickSchedule(np.array([[0.0, 0.0, 0.0, 0.0], [2.0, 1.0, 0.0, 0.0],
                                      [4.0, 1.0, 0.0, 0.0]]), "linear")
    default = load_scenario("default").with_overrides(duration=3.0)
    running = default.with_overrides(joystick=JoystickSchedule.constant(2.0, 0.0, 0.0),
                                     pushes=(), name="constant")
    faults = Faults(com_pos_noise=0.002, com_vel_noise=0.02, com_vel_bias=(0.05, 0.0, 0.0),
                    delay_ticks=2, mass_error=5.0, seed=3)
    floor = Faults(floor_height=0.05, floor_step=3)
    return {
        "biped3d_hop": ("biped3d_hop", _hop(2.0), RunOptions(robot="biped3d")),
        "biped3d_alternating_hop": ("biped3d", _hop(2.0), RunOptions(robot="biped3d")),
        "biped3d_ramp": ("biped3d", Scenario(duration=4.0, joystick=ramp, name="ramp"),
                         RunOptions(robot="biped3d")),
        "biped3d_run_2": ("biped3d", running.with_overrides(duration=4.0),
                          RunOptions(robot="biped3d")),
        "g1_hop": ("g1_hop", _hop(2.0), RunOptions(robot="g1")),
        "bolt_hop": ("bolt", _hop(2.0), RunOptions(robot="bolt", gait="two_feet")),
        "biped3d_point_hop": ("biped3d_hop", _hop(2.0), RunOptions(robot="biped3d_point")),
        "paper": ("paper", default, RunOptions()),
        "paper_projection": ("paper", default, RunOptions(tracker="projection")),
        "paper_direct": ("paper", default, RunOptions(tracker="direct")),
        "paper_faults": ("paper", default, RunOptions(faults=faults)),
        "paper_floor": ("paper", default, RunOptions(tracker="projection", faults=floor)),
        "paper_stairs": ("paper", load_scenario("stairs_up_down"),
                         RunOptions(tracker="projection")),
        "paper_stones": ("paper", load_scenario("stepping_stones"),
                         RunOptions(tracker="projection")),
        "raibert": ("raibert", default, RunOptions(tracker="projection")),
        "paper_plan": ("paper", default, RunOptions(record_plan=True)),
        "biped3d_faults": ("biped3d", running.with_overrides(duration=2.0),
                           RunOptions(robot="biped3d", faults=faults, record_plan=True)),
    }


def _summary(result) -> dict:
    return json.loads(json.dumps(result.summary, default=str))


def _outcome(result) -> str:
    """Hash of every log array (name, dtype, shape, bytes) and the summary."""
    digest = hashlib.sha256()
    for key in sorted(result.log):
        array = np.ascontiguousarray(result.log[key])
        digest.update(f"{key}{array.dtype}{array.shape}".encode())
        digest.update(array.tobytes())
    digest.update(json.dumps(_summary(result), sort_keys=True).encode())
    return digest.hexdigest()


def save(directory: Path) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    outcomes = {}
    for name, (controller, scenario, options) in runs().items():
        result = simulate(controller, scenario, options)
        outcomes[name] = _outcome(result)
        if not (directory / f"{name}.npz").exists():
            np.savez(directory / f"{name}.npz", **result.log)
        print(f"{name}: {result.summary['status']}, {result.summary['ticks']} ticks, "
              f"{outcomes[name][:12]}")
    with open(directory / "hashes.jsonl", "a") as out:
        out.write(json.dumps(outcomes) + "\n")


def compare(directory: Path) -> bool:
    reference: dict[str, str] = {}
    for line in (directory / "hashes.jsonl").read_text().splitlines():
        reference.update(json.loads(line))
    same = True
    for name, (controller, scenario, options) in runs().items():
        result = simulate(controller, scenario, options)
        digest = _outcome(result)
        known = digest == reference.get(name)
        same &= known
        print(f"{name}: {result.summary['status']}, {digest[:12]} "
              f"{'identical' if known else 'DIFFERENT'}")
    return same


def _recorded(name: str) -> list:
    """Per tick of run ``name``: (q, v, command, x_phys, tau) of the whole-body controller."""
    from bid_wbc.wbc.multibody import MultibodyController as cls

    observe, solve = cls.observe, cls.solve
    ticks: list = []
    last: list = [None]

    def recording_observe(self, q, v):
        last[0] = (np.array(q, dtype=float), np.array(v, dtype=float))
        return observe(self, q, v)

    def recording_solve(self, command):
        state = copy.deepcopy(command)
        result = solve(self, command)
        ticks.append((*last[0], state, result.tau.copy(), result.v_dot.copy()))
        return result

    cls.observe, cls.solve = recording_observe, recording_solve
    try:
        controller, scenario, options = runs()[name]
        simulate(controller, scenario, options)
    finally:
        cls.observe, cls.solve = observe, solve
    return ticks


def _problems(name: str, ticks: list) -> list:
    """The QP arrays built for every recorded tick by a fresh controller of run ``name``."""
    from bid_wbc.config import load_controller
    from bid_wbc.assembly import controller_robot, wbc_settings
    from bid_wbc.robot import load_robot
    from bid_wbc.wbc.multibody import MultibodyController

    controller_name, _, options = runs()[name]
    controller = load_controller(controller_name)
    settings = wbc_settings(controller, False)
    robot = controller_robot(load_robot(options.robot), settings, controller)
    wbc = MultibodyController(robot, settings, controller.template.gravity)
    out = []
    for q, v, command, *_ in ticks:
        wbc.observe(q, v)
        problem, _ = wbc._prepare(copy.deepcopy(command))
        out.append([np.array(getattr(problem, k)) for k in "HgAbClu"])
    return out


MULTIBODY = ("biped3d_hop", "biped3d_ramp", "g1_hop", "bolt_hop")


def record(directory: Path) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for name in MULTIBODY:
        ticks = _recorded(name)
        with open(directory / f"{name}.ticks.pkl", "wb") as out:
            pickle.dump({"ticks": ticks, "problems": _problems(name, ticks)}, out)
        print(f"{name}: {len(ticks)} ticks recorded")


def replay(directory: Path) -> bool:
    same = True
    for name in MULTIBODY:
        with open(directory / f"{name}.ticks.pkl", "rb") as handle:
            data = pickle.load(handle)
        problems = _problems(name, data["ticks"])
        bad = [k for k, (a, b) in enumerate(zip(problems, data["problems"]))
               if not all(np.array_equal(x, y) for x, y in zip(a, b))]
        same &= not bad and len(problems) == len(data["problems"])
        print(f"{name}: {len(problems)} ticks, QP arrays "
              f"{'identical' if not bad else f'DIFFERENT at ticks {bad[:5]}'}")
    return same


def _select_tick(flag: str) -> None:
    """``--compiled off``: every controller runs the Python path (the reference); ``on``: the
    compiled tick (an error if it is not built)."""
    from bid_wbc.wbc import compiled

    if flag == "off":
        compiled.use_compiled = lambda setting: False
    elif flag == "on":
        if not compiled.AVAILABLE:
            sys.exit(f"the compiled tick is not available: {compiled.unavailable_reason()}")
        compiled.use_compiled = lambda setting: True
    elif flag != "default":
        sys.exit(f"--compiled {flag}: on, off or default")


if __name__ == "__main__":
    args = sys.argv[1:]
    if "--compiled" in args:
        at = args.index("--compiled")
        _select_tick(args[at + 1])
        del args[at:at + 2]
    command, folder = args[0], Path(args[1])
    actions = {"save": save, "compare": compare, "record": record, "replay": replay}
    result = actions[command](folder)
    if command in ("compare", "replay"):
        sys.exit(0 if result else 1)
