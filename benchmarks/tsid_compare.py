"""Our whole-body control tick against TSID's, on the same robot, states and task set.

    /work/tsid-venv/bin/python benchmarks/tsid_compare.py [--repeats N] [--json]

TSID is not a dependency of bid_wbc: it runs from its own venv, built from source against the
same Pinocchio (4.1.0) as ours; benchmarks/TSID.md has the recipe.  Never run this in CI.

Robot and states
    robots/biped3d (50 kg, free flyer, 12 actuated joints, flat feet with 4 sole-corner contact
    points each).  The states are those of 1 s hop-in-place runs of our closed loop in MuJoCo:
    controller biped3d_hop (two-foot stances: *double support*) and biped3d (alternating
    single-leg stances: *single support*); every stance tick (``log["phase"] == 1``) is used,
    in the order the loop ran them.  Per tick: ``q`` (19,), ``v`` (18,) from the log, the
    desired net CoM force F_CoM,des = f_leg_des + m (0, 0, -9.81) [N] (the rate of linear
    momentum), and in single support the swing foot's spline reference (position [m],
    velocity [m/s], acceleration [m/s^2], world frame) that the loop gave the controller.

Ours (one tick) [us]
    ``MultibodyController.observe(q, v)`` (Pinocchio) + ``solve(FootCommand)`` (QP build +
    ProxQP dense solve, warm-started from the previous tick as in the loop), with the settings
    of controllers/biped3d_hop.toml (double support) or controllers/biped3d.toml (single), on
    the compiled tick when it is built (``bid_wbc.wbc.compiled``: the path ``bid-wbc bench``
    reports as ``mb_wbc_*_us``), else (or with ``--python``) on the Python path.

TSID (one tick) [us]
    the task references' ``setReference`` + ``formulation.computeProblemData(t, q, v)``
    (Pinocchio ``computeAllTerms`` + task Jacobians) + ``SolverHQuadProgFast.solve``
    (eiquadprog, active set, cold every tick) + ``formulation.getActuatorForces(sol)``.
    Same task set as ours, in an ``InverseDynamicsFormulationAccForce``:

    ============================  ==============================================================
    ours (bid_wbc.wbc)            TSID
    ============================  ==============================================================
    x = [v_dot, corner forces]    x = [dv, corner forces] (both eliminate the torques)
    root dynamics rows            the formulation's floating-base dynamics rows
    FootContact (4 corners),      Contact6d (4 corners, normal +z, mu, fmin 0, fmax on the
      mu 0.55, sum f_z <= 3000 N    sum of f_z), hard; Kp 0, Kd 20: sole accel = -20 * twist
      sole accel = -20 * twist
    torque limits                 TaskActuationBounds (hard)
    linear momentum = F_CoM,des   TaskComEquality, Kp = Kd = 0, reference acc = F_CoM,des / m
    angular momentum (PD)         TaskAMEquality, Kp 60 on L (ref L = 0): dL = -60 L
    torso orientation             TaskSE3Equality on the torso, translation masked out, world
                                    rows (the yaw row a task of its own when ours weights it
                                    apart: TSID's masks are 0 / 1)
    swing foot (pos + flat)       TaskSE3Equality on the swing sole (single support), same
    posture                       TaskJointPosture (robot.toml [posture])
    regularisation                Contact6d force regularisation + TSID's 1e-8 Hessian term
    ============================  ==============================================================

    Weights: ours act on residuals normalised by g and m g (dimensionless weights); TSID's
    weights multiply the squared residual in SI units.  The TSID weight of each task is ours
    converted to that scale (times the common factor g^2): CoM [m/s^2] and frame / posture
    tasks [m/s^2, rad/s^2] keep our weight w, the angular momentum rate [N m] gets w / m^2, the
    force regularisation reg_force / m^2.  The two costs are then alike, not identical: our
    angular-momentum target also has a torso-orientation term (kp I_G e), TSID's AM task only
    damps L; ours regularises v_dot, tau and each corner force, TSID regularises the feet's
    wrenches; our angular-momentum yaw row weighted apart has no TSID counterpart (no mask on
    TaskAMEquality).  What the timing compares is the same robot, state, task set and problem
    size; the CoM accelerations of the two solutions differ by a few tenths of m/s^2.

Sanity check: every timed tick of ours must be SOLVED and every TSID solve status 0; for a few
states the CoM acceleration [m/s^2] each solution gives (Pinocchio on the same model) is printed
against the desired F_CoM,des / m.

Output: per support, the median tick [us] of ours and TSID, the ratio ours / TSID, and the
problem sizes (variables / equalities / inequalities); ``--json`` prints a dict instead.
"""
from __future__ import annotations

import argparse
import json
from dataclasses import replace
import os
import statistics
import sys
import time
from importlib.metadata import version as _version
from pathlib import Path

import numpy as np
import pinocchio as pin

try:
    import bid_wbc  # noqa: F401
except ModuleNotFoundError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

try:
    import tsid
except ModuleNotFoundError:
    sys.exit("tsid is not installed in this Python: run this script with the TSID venv "
             "(/work/tsid-venv/bin/python), see benchmarks/TSID.md")

from bid_wbc.config import load_controller  # noqa: E402
from bid_wbc.assembly import wbc_settings  # noqa: E402
from bid_wbc.robot import load_robot  # noqa: E402
from bid_wbc.run import RunOptions, simulate  # noqa: E402
from bid_wbc.scenario import JoystickSchedule, Scenario  # noqa: E402
from bid_wbc.wbc import compiled as _compiled  # noqa: E402
from bid_wbc.wbc.controller import QpStatus  # noqa: E402
from bid_wbc.wbc.multibody import FootCommand, MultibodyController, SwingReference  # noqa: E402

ROBOT = "biped3d"
#: support -> controller whose closed loop gives the states (and whose [wbc] settings we use)
RUNS = {"single": "biped3d", "double": "biped3d_hop"}
RUN_DURATION = 1.0   # [s] of closed loop per support
CONTACT_AGE = np.array([0.05, 0.05])  # [s]: past the 10 ms force ramp, as TSID has none


# ---------------------------------------------------------------------------------- states
def collect_states(controller_name: str, support: str) -> list[dict]:
    """Stance ticks of a 1 s hop-in-place run: dicts with q (nq,), v (nv,), stance legs,
    f_com_des (3,) [N] and swing {leg: SwingReference}."""
    controller = load_controller(controller_name)
    mass, gravity = controller.template.mass, controller.template.gravity
    swings: list[dict] = []   # the swing references the loop gave the controller, per tick
    solve = MultibodyController.solve

    def recording_solve(self, command):
        swings.append({leg: SwingReference(*(np.array(a, float) for a in ref))
                       for leg, ref in command.swing.items()})
        return solve(self, command)

    MultibodyController.solve = recording_solve
    try:
        result = simulate(controller_name, Scenario(duration=RUN_DURATION,
                                                    joystick=JoystickSchedule.constant(0, 0, 0),
                                                    name="tsid_compare"),
                          RunOptions(robot=ROBOT))
    finally:
        MultibodyController.solve = solve
    log = result.log
    if result.summary["status"] != "ok" or len(swings) != len(log["t"]):
        raise RuntimeError(f"run {controller_name}: {result.summary.get('reason')}")
    weight = np.array([0.0, 0.0, -mass * gravity])
    states = []
    for k in np.flatnonzero(log["phase"] == 1):
        if support == "double":
            legs = (0, 1)
        else:
            legs = (int(log["stance_leg"][k]),)
        swing = {leg: ref for leg, ref in swings[k].items() if leg not in legs}
        if support == "single" and len(swing) != 1:
            continue
        states.append({"q": log["q"][k].copy(), "v": log["v"][k].copy(), "stance_legs": legs,
                       "f_com_des": log["f_leg_des"][k] + weight, "swing": swing})
    return states


# ---------------------------------------------------------------------------------- ours
class Ours:
    """Our tick: MultibodyController.observe + solve (``compiled``: on the compiled tick;
    None: when it is built)."""

    def __init__(self, robot, controller_name: str, compiled: bool | None = None):
        controller = load_controller(controller_name)
        self.settings = wbc_settings(controller, False)
        self.compiled = _compiled.AVAILABLE if compiled is None else compiled
        self.wbc = MultibodyController(robot, replace(self.settings, compiled=self.compiled),
                                       controller.template.gravity)

    def command(self, state: dict) -> FootCommand:
        return FootCommand(state["stance_legs"], state["f_com_des"], CONTACT_AGE,
                           state["swing"], heading=0.0, yaw_rate=0.0)

    def tick(self, state: dict, command: FootCommand):
        self.wbc.observe(state["q"], state["v"])
        return self.wbc.solve(command)

    def sizes(self) -> tuple[int, int, int]:
        p = self.wbc.last_problem
        return p.layout.n, p.A.shape[0], p.C.shape[0]


# ---------------------------------------------------------------------------------- TSID
def _vec(*values) -> np.ndarray:
    return np.array(values, dtype=float)


def _yaw_weight(settings, name: str, phase: str) -> float:
    """Relative weight of a task's yaw row (1 when these settings have none)."""
    try:
        return settings.weight(name, phase)
    except AttributeError:
        return 1.0


def _split_yaw(name: str, weight: float, yaw_weight: float, position: bool = False):
    """(name, mask, weight) of the TSID SE3 tasks for one of ours: the angular rows (and the
    translation rows if ``position``), the world-z rotation row apart when weighted apart."""
    lin = 1.0 if position else 0.0
    if yaw_weight == 1.0:
        return [(name, _vec(lin, lin, lin, 1, 1, 1), weight)]
    return [(name, _vec(lin, lin, lin, 1, 1, 0), weight),
            (f"{name}_yaw", _vec(0, 0, 0, 0, 0, 1), weight * yaw_weight)]


class Tsid:
    """TSID's tick with our task set: one formulation + solver per set of stance legs."""

    def __init__(self, robot, settings, torso_frame: str, gravity: float):
        urdf = Path(robot.urdf_path)
        self.robot = robot
        self.s = settings
        self.torso_frame = torso_frame
        self.wrapper = tsid.RobotWrapper(str(urdf), [str(urdf.parent)],
                                         pin.JointModelFreeFlyer(), False)
        model = self.wrapper.model()
        if list(model.names) != list(robot.model.names) or model.nv != robot.nv:
            raise RuntimeError("TSID's model of the URDF differs from ours (joint order)")
        mass = pin.computeTotalMass(model)
        if abs(mass - robot.mass) > 1e-9 * robot.mass:
            raise RuntimeError(f"TSID's mass {mass} kg != ours {robot.mass} kg")
        if not np.allclose(model.gravity.linear, [0.0, 0.0, -gravity]):
            raise RuntimeError(f"TSID's gravity {model.gravity.linear} != (0, 0, -{gravity})")
        self.mass = robot.mass
        self.mu = settings.mu if settings.mu is not None else robot.mu
        self.fmax = settings.max_leg_force if settings.max_leg_force is not None \
            else robot.max_leg_force
        self.problems: dict[tuple, dict] = {}

    def _problem(self, legs: tuple[int, ...], q, v) -> dict:
        """The formulation for these stance legs (built once, like our QP builders)."""
        problem = self.problems.get(legs)
        if problem is not None:
            return problem
        s, robot, w = self.s, self.robot, self.wrapper
        m = self.mass
        stance = "stance"
        form = tsid.InverseDynamicsFormulationAccForce("tsid", w, False)
        form.computeProblemData(0.0, q, v)
        data = form.data()
        # the formulation keeps C++ references to its tasks and contacts: keep them alive
        keep = [w]
        for leg in legs:
            frame = robot.foot_frames[leg]
            contact = tsid.Contact6d(f"contact_{frame}", w, frame,
                                     np.ascontiguousarray(robot.contact_points[leg].T),
                                     _vec(0, 0, 1), self.mu, 0.0, self.fmax)
            contact.setKp(np.zeros(6))
            contact.setKd(s.contact_damping * np.ones(6))
            contact.setReference(w.framePosition(data, w.model().getFrameId(frame)))
            # TSID regularises the foot's wrench (its default weights 1, 1, 1e-3, 2, 2, 2)
            form.addRigidContact(contact, s.reg_force / m**2, 1.0, 0)
            keep.append(contact)
        com = tsid.TaskComEquality("com", w)
        com.setKp(np.zeros(3))
        com.setKd(np.zeros(3))
        form.addMotionTask(com, s.weight("w_momentum", stance), 1, 0.0)
        am = tsid.TaskAMEquality("am", w)
        am.setKp(s.angular_momentum_kd * np.ones(3))   # dL_des = -Kp (L - 0)
        am.setKd(np.zeros(3))
        form.addMotionTask(am, s.weight("w_angular_momentum", stance) / m**2, 1, 0.0)
        am_ref = tsid.TrajectorySample(3)
        am_ref.value(np.zeros(3))
        am_ref.derivative(np.zeros(3))
        am_ref.second_derivative(np.zeros(3))
        am.setReference(am_ref)
        # torso orientation, world-aligned rows; ours weights the yaw row apart
        # (torso_yaw_weight): TSID's masks are 0 / 1, so the yaw row is a task of its own then
        torso_ref = tsid.TrajectorySample(12, 6)
        torso_ref.value(pin.SE3.Identity())   # heading 0; translation masked out
        torso_ref.derivative(np.zeros(6))
        torso_ref.second_derivative(np.zeros(6))
        w_torso = s.weight("w_torso", stance)
        for name, mask, weight in _split_yaw("torso", w_torso,
                                             _yaw_weight(s, "torso_yaw_weight", stance)):
            task = tsid.TaskSE3Equality(name, w, self.torso_frame)
            task.setKp(s.torso_kp * np.ones(6))
            task.setKd(s.torso_kd * np.ones(6))
            task.useLocalFrame(False)
            task.setMask(mask)
            task.setReference(torso_ref)
            form.addMotionTask(task, weight, 1, 0.0)
            keep.append(task)
        keep.append(torso_ref)
        # swing foot: position + orientation (flat, yaw = heading), world-aligned rows
        swing = {}
        w_swing = s.weight("w_swing_foot", stance)
        for leg in (0, 1):
            if leg in legs:
                continue
            swing[leg] = []
            for name, mask, weight in _split_yaw(f"swing_{leg}", w_swing,
                                                 _yaw_weight(s, "swing_yaw_weight", stance),
                                                 position=True):
                task = tsid.TaskSE3Equality(name, w, robot.foot_frames[leg])
                task.setKp(s.swing_kp * np.ones(6))
                task.setKd(s.swing_kd * np.ones(6))
                task.useLocalFrame(False)
                task.setMask(mask)
                form.addMotionTask(task, weight, 1, 0.0)
                swing[leg].append(task)
        na = robot.n_actuated
        posture = tsid.TaskJointPosture("posture", w)
        posture.setKp(s.posture_kp * np.ones(na))
        posture.setKd(s.posture_kd * np.ones(na))
        posture_ref = tsid.TrajectorySample(na)
        posture_ref.value(robot.posture[robot.nq - na:].copy())
        posture_ref.derivative(np.zeros(na))
        posture_ref.second_derivative(np.zeros(na))
        posture.setReference(posture_ref)
        form.addMotionTask(posture, s.weight("w_posture", stance), 1, 0.0)
        bounds = tsid.TaskActuationBounds("torque_limits", w)
        bounds.setBounds(-robot.torque_limits, robot.torque_limits)
        form.addActuationTask(bounds, 1.0, 0, 0.0)
        solver = tsid.SolverHQuadProgFast("eiquadprog")
        solver.resize(form.nVar, form.nEq, form.nIn)
        com_ref = tsid.TrajectorySample(3)
        com_ref.value(np.zeros(3))
        com_ref.derivative(np.zeros(3))
        keep += [am, am_ref, posture, posture_ref, bounds]
        problem = {"form": form, "solver": solver, "com": com, "com_ref": com_ref,
                   "swing": swing, "sizes": (form.nVar, form.nEq, form.nIn), "keep": keep}
        self.problems[legs] = problem
        return problem

    def command(self, state: dict) -> tuple:
        """The references of one tick as TSID samples (built outside the timing, like our
        FootCommand)."""
        problem = self._problem(state["stance_legs"], state["q"], state["v"])
        swing = {}
        for leg, ref in state["swing"].items():
            sample = tsid.TrajectorySample(12, 6)
            sample.value(pin.SE3(np.eye(3), ref.position))   # flat, yaw = heading = 0
            sample.derivative(np.concatenate([ref.velocity, np.zeros(3)]))
            sample.second_derivative(np.concatenate([ref.acceleration, np.zeros(3)]))
            swing[leg] = sample
        return problem, state["f_com_des"] / self.mass, swing

    @staticmethod
    def prepare(state: dict, command: tuple):
        """References + computeProblemData (Pinocchio and the tasks): the HQP data."""
        problem, com_acc, swing = command
        problem["com_ref"].second_derivative(com_acc)
        problem["com"].setReference(problem["com_ref"])
        for leg, sample in swing.items():
            for task in problem["swing"][leg]:
                task.setReference(sample)
        return problem["form"].computeProblemData(0.0, state["q"], state["v"])

    @staticmethod
    def solve(command: tuple, hqp):
        """eiquadprog on the HQP data, and the torques."""
        problem = command[0]
        sol = problem["solver"].solve(hqp)
        problem["form"].getActuatorForces(sol)
        return sol

    def tick(self, state: dict, command: tuple):
        return self.solve(command, self.prepare(state, command))


# ---------------------------------------------------------------------------------- compare
def com_acceleration(model: pin.Model, data: pin.Data, q, v, a) -> np.ndarray:
    """CoM acceleration [m/s^2] of the generalised acceleration ``a``."""
    pin.centerOfMass(model, data, q, v, a)
    return data.acom[0].copy()


def compare(support: str, repeats: int, robot, compiled: bool | None = None) -> dict:
    controller_name = RUNS[support]
    states = collect_states(controller_name, support)
    ours = Ours(robot, controller_name, compiled)
    theirs = Tsid(robot, ours.settings, ours.wbc.torso_frame,
                  load_controller(controller_name).template.gravity)
    ours_cmds = [ours.command(s) for s in states]
    tsid_cmds = [theirs.command(s) for s in states]
    clock = time.perf_counter
    times = {"ours": [], "tsid": []}          # whole tick [us]
    first = {"ours": [], "tsid": []}          # ours: observe; TSID: references + problem data
    second = {"ours": [], "tsid": []}         # ours: QP build + solve; TSID: solve + torques
    failures = {"ours": 0, "tsid": 0}
    iterations = []
    observe, solve = ours.wbc.observe, ours.wbc.solve
    prepare, solve_tsid = theirs.prepare, theirs.solve
    for state, cmd in zip(states, ours_cmds):   # warm-up pass (builders, solver init)
        ours.tick(state, cmd)
    for state, cmd in zip(states, tsid_cmds):
        theirs.tick(state, cmd)
    for _ in range(repeats):   # alternate whole passes, so that drift affects both alike
        for state, cmd in zip(states, ours_cmds):
            t0 = clock()
            observe(state["q"], state["v"])
            t1 = clock()
            result = solve(cmd)
            t2 = clock()
            times["ours"].append((t2 - t0) * 1e6)
            first["ours"].append((t1 - t0) * 1e6)
            second["ours"].append((t2 - t1) * 1e6)
            failures["ours"] += result.status != QpStatus.SOLVED
            iterations.append(result.iterations)
        for state, cmd in zip(states, tsid_cmds):
            t0 = clock()
            hqp = prepare(state, cmd)
            t1 = clock()
            sol = solve_tsid(cmd, hqp)
            t2 = clock()
            times["tsid"].append((t2 - t0) * 1e6)
            first["tsid"].append((t1 - t0) * 1e6)
            second["tsid"].append((t2 - t1) * 1e6)
            failures["tsid"] += sol.status != 0
    # sanity: CoM acceleration of each solution against the desired one, on a few states
    model = robot.model
    data = model.createData()
    checks = []
    for i in np.linspace(0, len(states) - 1, 4).astype(int):
        state = states[i]
        q, v = state["q"], state["v"]
        mine = ours.tick(state, ours_cmds[i])
        sol = theirs.tick(state, tsid_cmds[i])
        form = tsid_cmds[i][0]["form"]
        checks.append({
            "tick": int(i), "stance_legs": list(state["stance_legs"]),
            "desired": (state["f_com_des"] / robot.mass).tolist(),
            "ours": com_acceleration(model, data, q, v, mine.v_dot).tolist(),
            "tsid": com_acceleration(model, data, q, v, form.getAccelerations(sol)).tolist(),
        })
    sizes_tsid = {legs: p["sizes"] for legs, p in theirs.problems.items()}
    ours_us = statistics.median(times["ours"])
    tsid_us = statistics.median(times["tsid"])
    return {
        "support": support, "controller": controller_name, "states": len(states),
        "ours_compiled": ours.compiled,
        "samples": len(times["ours"]),
        "ours_us": ours_us, "tsid_us": tsid_us, "ratio": ours_us / tsid_us,
        "ours_observe_us": statistics.median(first["ours"]),
        "ours_qp_us": statistics.median(second["ours"]),
        "tsid_problem_data_us": statistics.median(first["tsid"]),
        "tsid_solve_us": statistics.median(second["tsid"]),
        "ours_p90_us": float(np.percentile(times["ours"], 90)),
        "tsid_p90_us": float(np.percentile(times["tsid"], 90)),
        "ours_iterations_median": statistics.median(iterations),
        "ours_sizes": list(ours.sizes()),           # n vars, n eq, n ineq
        "tsid_sizes": list(next(iter(sizes_tsid.values()))),
        "ours_failures": failures["ours"], "tsid_failures": failures["tsid"],
        "com_acc_checks": checks,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=10,
                        help="timed passes over each support's states (default 10)")
    parser.add_argument("--json", action="store_true", help="print a JSON dict")
    parser.add_argument("--python", action="store_true",
                        help="time our Python path (default: the compiled tick when built)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    robot = load_robot(ROBOT)
    compiled = False if args.python else None
    rows = [compare(support, args.repeats, robot, compiled) for support in ("single", "double")]
    report = {
        "robot": ROBOT, "repeats": args.repeats, "cpus": os.cpu_count(),
        "ours_path": "compiled" if rows[0]["ours_compiled"] else "python",
        "pinocchio": pin.__version__, "tsid": _version("tsid"),
        "results": {row["support"]: row for row in rows},
    }
    ok = all(r["ours_failures"] == 0 and r["tsid_failures"] == 0 for r in rows)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0 if ok else 1
    print(f"robot {ROBOT}, Pinocchio {pin.__version__}, TSID {report['tsid']}, "
          f"{args.repeats} passes over the stance ticks of a {RUN_DURATION:g} s run; "
          f"ours: the {report['ours_path']} tick")
    print("CoM acceleration [m/s^2]: desired F_CoM,des/m | ours | TSID")
    for r in rows:
        for c in r["com_acc_checks"]:
            fmt = lambda a: "(" + ", ".join(f"{x:7.2f}" for x in a) + ")"  # noqa: E731
            print(f"  {r['support']:>6} tick {c['tick']:3d} legs {c['stance_legs']}: "
                  f"{fmt(c['desired'])} | {fmt(c['ours'])} | {fmt(c['tsid'])}")
    print()
    header = (f"{'support':>7} {'ticks':>6} {'ours [us]':>10} {'TSID [us]':>10} "
              f"{'ours/TSID':>10}  {'ours n/eq/in':>13}  {'TSID n/eq/in':>13}  failures")
    print(header)
    for r in rows:
        print(f"{r['support']:>7} {r['samples']:6d} {r['ours_us']:10.1f} {r['tsid_us']:10.1f} "
              f"{r['ratio']:10.2f}  {'/'.join(map(str, r['ours_sizes'])):>13}  "
              f"{'/'.join(map(str, r['tsid_sizes'])):>13}  "
              f"{r['ours_failures']}/{r['tsid_failures']}")
    for r in rows:
        print(f"{r['support']:>7}: ours = observe {r['ours_observe_us']:.1f} + QP build and "
              f"solve {r['ours_qp_us']:.1f} us (ProxQP warm start, median "
              f"{r['ours_iterations_median']:g} iterations); TSID = references and problem data "
              f"{r['tsid_problem_data_us']:.1f} + eiquadprog (cold) "
              f"{r['tsid_solve_us']:.1f} us  (medians)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
