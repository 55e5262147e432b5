"""A controller for a multibody robot from its model: ``bid-wbc tune ROBOT --out FILE.toml``.

Every value follows from the :class:`~bid_wbc.robot.RobotModel` by the rules the hand-made
controllers were written with (controllers/biped3d.toml, biped3d_hop.toml, g1_hop.toml, bolt.toml),
with biped3d as the reference: 50 kg, legs of :data:`REF_LEG` = 1.14 m from the first leg joint
to the sole,
stance 0.15 s.  Lengths scale with the leg, times with sqrt(leg / g), accelerations of the CoM
not at all (Froude scaling: a / g is scale-free), rates and gains with sqrt(g / leg):

* mass: the robot's, exactly; heights: touch-down 0.9 of the CoM's height above the soles with
  straight legs (all joints 0), apex = touch-down + 10 % of it, apex_td_min half that hop;
* stance time: 0.15 s * sqrt(leg / 1.14 m), lengthened (by 5 % steps) until the peak vertical
  force of the planned hop in place, per leg, is within 80 % of what the leg joints' torque
  limits hold (limit / lever, the lever the foot Jacobian's vertical row at the posture) and
  within the robot's max_leg_force;
* sway 0.3 of half the hip width (alternating; 0 for two_feet), swing lift 0.105 of the leg;
* command shaping 0.102 g, yaw 0.232 g / leg, time constant 1.47 sqrt(leg / g);
* [wbc]: biped3d's (alternating) or biped3d_hop's (two_feet) dimensionless weights, the gains
  [1/s^2] scaled by g / leg and [1/s] by sqrt(g / leg); the posture is robot.toml's.

:func:`tune` returns a :class:`Tuned` (the TOML text with one comment per value, the lines the
CLI prints, the warnings); :func:`tuned_controller` the loaded :class:`ControllerConfig`.  A
shipped controller is tune's output plus hand overrides, each with its reason
(``--overrides FILE.toml``, :mod:`bid_wbc.tune_overrides`; controllers/overrides/).
"""
from __future__ import annotations

import math
import textwrap
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .config import GAITS, ControllerConfig, template_from_table
from .errors import ConfigError, NoPlanError
from .template.vertical import free_parameter
from .tune_overrides import Overrides, Table, apply_overrides, check_controller_text

GRAVITY = 9.81
REF_LEG = 1.14          # biped3d's leg as measured here: first leg joint to sole, straight [m]
REF_STANCE = 0.15       # biped3d's stance time [s]
TOUCHDOWN_RATIO = 0.9   # touch-down height / straight-leg CoM height (biped3d 1.0 / 1.11, G1)
HOP_RATIO = 0.10        # (apex - touch-down) / touch-down (biped3d 0.1 / 1.0)
FORCE_MARGIN = 0.8      # share of the joints' force bound the planned peak may use
SWAY_RATIO = 0.3        # sway / half the hip width (biped3d 0.03 / 0.10)
SWING_RATIO = 0.12 / REF_LEG   # swing lift / leg (biped3d 0.12 m)
ACCEL_RATIO = 1.0 / GRAVITY    # command_accel / g (biped3d 1 m/s^2)
YAW_ACCEL_RATIO = 2.0 * REF_LEG / GRAVITY          # command_yaw_accel / (g / leg)
TIME_CONSTANT_RATIO = 0.5 / math.sqrt(REF_LEG / GRAVITY)  # time constant / sqrt(leg / g)
MAX_STANCE_STRETCH = 2.0  # the stance time is lengthened at most to this multiple


@dataclass(frozen=True)
class LegGeometry:
    """What the tuning needs of the robot's legs, measured with Pinocchio [m]."""

    leg_length: float        # hip to sole, straight legs (all joints 0)
    com_height_straight: float  # CoM above the soles, straight legs
    com_height_posture: float   # CoM above the soles at robot.toml's posture
    hip_width: float         # lateral distance of the two hips (first joints of the legs)
    foot_spacing: float      # lateral distance of the feet at the posture
    foot_length: float       # fore-aft extent of a foot's contact points (0: a point foot)
    force_bound: float       # largest vertical force of one foot the joints hold at the posture [N]
    limiting_joint: str      # the joint that sets force_bound
    ankle_limit: float       # smallest torque limit of the pitch joints below the knee [N m]
    upper_joints: int = 0    # actuated joints outside the legs (an upper body: waist, arms, head)


@dataclass
class Tuned:
    """A tuned controller: ``text`` (the TOML file), ``notes`` (what was chosen, printed),
    ``warnings`` (limits that make running unlikely, for stderr)."""

    text: str
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


# ----------------------------------------------------------------- the robot's geometry
def _leg_joints(robot, data, foot: str) -> list[int]:
    """Pinocchio joint ids from the hip down to the joint that carries ``foot`` (root excluded)."""
    frame = robot.model.frames[robot.model.getFrameId(foot)]
    first = 2 if robot.root_joint != "fixed" else 1
    return [j for j in robot.model.supports[frame.parentJoint] if j >= first]


def _foot_positions(robot, data, q) -> list[np.ndarray]:
    """World positions of the two foot frames at ``q`` [m]."""
    pin.framesForwardKinematics(robot.model, data, q)
    return [data.oMf[robot.model.getFrameId(f)].translation.copy() for f in robot.foot_frames]


def _force_bound(robot, data, foot: str, joints: list[int]) -> tuple[float, str]:
    """Largest vertical foot force [N] the leg's torque limits hold at the posture: the smallest
    limit / lever over the leg joints, the lever being the foot Jacobian's vertical entry
    (the horizontal distance of a pitch joint from the foot) [m]."""
    model = robot.model
    pin.computeJointJacobians(model, data, robot.posture)
    pin.framesForwardKinematics(model, data, robot.posture)
    jac = pin.getFrameJacobian(model, data, model.getFrameId(foot), pin.LOCAL_WORLD_ALIGNED)
    bound, name = math.inf, "none"
    for j in joints:
        if model.joints[j].nv != 1:
            continue
        iv = model.joints[j].idx_v
        lever = abs(jac[2, iv])
        limit = robot.torque_limits[iv - robot.root_nv]
        if lever > 1e-3 and limit / lever < bound:
            bound, name = limit / lever, model.names[j]
    return bound, name


def _ankle_limit(robot, data, joints: list[int]) -> float:
    """Smallest torque limit [N m] of the pitch joints (axis within 45 degrees of the world's
    y at the neutral configuration) in the lower half of the leg chain; inf when none."""
    model = robot.model
    q0 = pin.neutral(model)
    pin.computeJointJacobians(model, data, q0)
    lower = joints[len(joints) // 2 + 1:] if len(joints) > 2 else []
    limits = []
    for j in lower:
        if model.joints[j].nv != 1:
            continue
        iv = model.joints[j].idx_v
        axis = pin.getJointJacobian(model, data, j, pin.WORLD)[3:, iv]
        if np.linalg.norm(axis) > 0 and abs(axis[1]) > 0.7 * np.linalg.norm(axis):
            limits.append(robot.torque_limits[iv - robot.root_nv])
    return float(min(limits)) if limits else math.inf


def leg_geometry(robot) -> LegGeometry:
    """Measure the legs of a multibody robot (contact model rigid_foot) at its neutral
    configuration (straight legs) and at robot.toml's posture."""
    if robot.contact_model != "rigid_foot" or robot.root_joint != "free_flyer":
        raise ConfigError("robot", robot.name, "tune needs a multibody robot (root_joint "
                          "free_flyer, contact model rigid_foot)",
                          str(robot.toml_path) if robot.toml_path else None)
    model, data = robot.model, robot.new_data()
    q0 = pin.neutral(model)
    feet0 = _foot_positions(robot, data, q0)
    legs = [_leg_joints(robot, data, f) for f in robot.foot_frames]
    hips = [data.oMi[leg[0]].translation.copy() for leg in legs]
    com0 = pin.centerOfMass(model, data, q0)
    feet = _foot_positions(robot, data, robot.posture)
    bounds = [_force_bound(robot, data, f, leg) for f, leg in zip(robot.foot_frames, legs)]
    force_bound, limiting = min(bounds)
    points = robot.contact_points[0]
    return LegGeometry(
        leg_length=float(np.mean([np.linalg.norm(h - f) for h, f in zip(hips, feet0)])),
        com_height_straight=float(com0[2] - np.mean([f[2] for f in feet0])),
        com_height_posture=float(robot.com_posture[2] - np.mean([f[2] for f in feet])),
        hip_width=float(abs(hips[0][1] - hips[1][1])),
        foot_spacing=float(abs(feet[0][1] - feet[1][1])),
        foot_length=float(np.ptp(points[:, 0])) if len(points) else 0.0,
        force_bound=float(force_bound), limiting_joint=limiting,
        ankle_limit=min(_ankle_limit(robot, data, leg) for leg in legs),
        upper_joints=len(robot.actuated_joints) - sum(model.joints[j].nv for leg in legs
                                                       for j in leg))


# ----------------------------------------------------------------- the template's values
def peak_hop_force(mass: float, touchdown: float, apex: float, stance_time: float,
                   gravity: float = GRAVITY) -> float:
    """Peak vertical force [N] of the template's stance for a hop in place: zddot + g =
    12 p~ t (t - T) peaks at t = T / 2 at -3 p~ T^2 [m/s^2]."""
    zdot_td = -math.sqrt(2.0 * gravity * (apex - touchdown))
    p_tilde = free_parameter(zdot_td, touchdown, stance_time, apex, gravity)
    return -3.0 * p_tilde * stance_time ** 2 * mass


def stance_time_for(mass: float, touchdown: float, apex: float, scaled: float,
                    leg_force: float, legs: int) -> tuple[float, float]:
    """The stance time [s] from ``scaled`` up (5 % steps, at most :data:`MAX_STANCE_STRETCH`
    times) whose peak hop force per leg (``legs`` share it) fits ``leg_force`` [N], and that
    peak per leg [N]."""
    stance = scaled
    while True:
        peak = peak_hop_force(mass, touchdown, apex, stance) / legs
        if peak <= leg_force or stance >= MAX_STANCE_STRETCH * scaled:
            return stance, peak
        stance *= 1.05


def _round(value: float, digits: int = 3) -> float:
    """``value`` to ``digits`` significant digits (a readable TOML number)."""
    if value == 0 or not math.isfinite(value):
        return value
    return float(f"{value:.{digits}g}")


def _template_table(robot, geo: LegGeometry, gait: str, tuned: Tuned) -> Table:
    """The ``[template]`` table and the notes / warnings of its choices."""
    g, leg, mass = GRAVITY, geo.leg_length, robot.mass
    legs = 2 if gait == "two_feet" else 1
    touchdown = _round(TOUCHDOWN_RATIO * geo.com_height_straight)
    apex = _round(touchdown * (1.0 + HOP_RATIO))
    scaled = REF_STANCE * math.sqrt(leg / REF_LEG)
    leg_force = min(FORCE_MARGIN * geo.force_bound, robot.max_leg_force)
    try:
        stance, peak = stance_time_for(mass, touchdown, apex, scaled, leg_force, legs)
    except NoPlanError as exc:
        raise ConfigError("template.stance_time", round(scaled, 3), str(exc)) from None
    lengthened = stance > scaled * 1.001
    stance = _round(stance)
    peak = peak_hop_force(mass, touchdown, apex, stance) / legs
    sway = 0.0 if gait == "two_feet" else _round(min(SWAY_RATIO * geo.hip_width / 2,
                                                     touchdown / 4))
    t = Table("template")
    t.add("mass", float(mass), "m [kg]: the robot's mass, exactly")
    t.add("gravity", g, "g [m/s^2]")
    t.add("z_floor", 0.0, "the foot frames lie on the floor in stance [m]")
    t.add("apex_height", apex, f"[m]: touch-down + {HOP_RATIO:.0%} of it (biped3d 1.1 over 1.0)")
    t.add("touchdown_height", touchdown,
          f"[m]: {TOUCHDOWN_RATIO} x the CoM's {geo.com_height_straight:.3f} m above the soles "
          f"with straight legs (biped3d 1.0; at the posture {geo.com_height_posture:.3f} m)")
    why = (f"0.15 s x sqrt({leg:.3f} / {REF_LEG} m legs) = {scaled:.3f} s" if
           not lengthened else
           f"0.15 s x sqrt(leg {leg:.3f} / {REF_LEG} m) = {scaled:.3f} s lengthened")
    t.add("stance_time", stance, f"T_s [s]: {why}; peak force per leg {peak:.0f} N = "
          f"{peak / (mass * g):.1f} m g, within {leg_force:.0f} N")
    t.add("sway_offset", sway, "two_feet: no sway [m]" if gait == "two_feet" else
          f"[m]: {SWAY_RATIO} x half the hip width {geo.hip_width:.3f} m (biped3d 0.03)")
    t.add("apex_td_min", _round((apex - touchdown) / 2), "[m]: half the hop (biped3d 0.05 / 0.1)")
    t.add("cmp_nodes", 16)
    t.add("swing_height", _round(SWING_RATIO * leg),
          f"swing-foot lift [m]: biped3d's 0.12 x leg {leg:.3f} / {REF_LEG} m")
    t.add("first_stance_leg", "left")
    t.add("gait", gait)
    t.add("foot_spacing", _round(geo.foot_spacing),
          "two_feet: the feet's lateral distance at the posture [m]")
    t.add("min_flight_time", _round(0.05 * math.sqrt(leg / REF_LEG)),
          f"[s]: biped3d's 0.05 s x sqrt(leg / {REF_LEG} m)")
    t.add("command_accel", _round(ACCEL_RATIO * g), "[m/s^2]: 0.102 g (biped3d 1.0)")
    t.add("command_yaw_accel", _round(YAW_ACCEL_RATIO * g / leg),
          f"[rad/s^2]: 0.232 g / leg (biped3d 2.0)")
    t.add("command_time_constant", _round(TIME_CONSTANT_RATIO * math.sqrt(leg / g)),
          "[s]: 1.47 sqrt(leg / g) (biped3d 0.5)")
    tuned.notes += [
        f"{robot.name}: {mass:.3f} kg, legs {leg:.3f} m hip to sole, CoM {geo.com_height_straight:.3f}"
        f" m above the soles with straight legs ({geo.com_height_posture:.3f} m at the posture)",
        f"heights: touch-down {touchdown:g} m (0.9 x straight), apex {apex:g} m (+10 %)",
        f"stance {stance:g} s ({why}): peak {peak:.0f} N per leg ({gait}); the joints hold "
        f"{geo.force_bound:.0f} N ({geo.limiting_joint}), max_leg_force {robot.max_leg_force:.0f} N",
        f"sway {sway:g} m, swing lift {_round(SWING_RATIO * leg):g} m, feet {geo.foot_spacing:.3f} m "
        "apart",
    ]
    if peak > leg_force * 1.001:
        tuned.warnings.append(
            f"the planned peak force {peak:.0f} N per leg exceeds {leg_force:.0f} N (80 % of what "
            f"{geo.limiting_joint}'s torque limit holds, or max_leg_force) even at a "
            f"{stance:g} s stance: the legs are too weak to hop {apex - touchdown:.3f} m")
    return t


# ----------------------------------------------------------------- the whole-body QP's values
UPPER_BODY_POSTURE = 1e-3
"""``w_posture`` of a robot with actuated joints outside its legs.  Hopping in place on both feet
with tune's controller, Talos (example-robot-data, 93 kg, 32 such joints) tilted 10.7 degrees
and drifted 13 cm in 6 s with biped3d's 1e-4, 2.1 degrees and 3.9 cm with 1e-3."""
_WEIGHTS = {"w_momentum": 1.0, "w_angular_momentum": 5.0, "w_torso": 1.0, "w_swing_foot": 1.0,
            "w_posture": 1e-4, "reg_acceleration": 1e-6, "reg_force": 1e-6, "reg_torque": 1e-6}
_STIFFNESS = {"angular_momentum_kp": 400.0, "torso_kp": 200.0, "swing_kp": 900.0,
              "posture_kp": 100.0}   # [1/s^2] at biped3d's leg
_DAMPING = {"angular_momentum_kd": 60.0, "torso_kd": 30.0, "swing_kd": 60.0, "posture_kd": 20.0,
            "contact_damping": 20.0}  # [1/s]
_YAW = {"torso_yaw_weight": 1.0, "torso_yaw_kp": 40.0, "torso_yaw_kd": 4.0,
        "angular_momentum_yaw_weight": 0.001}
_PHASES = {"alternating": ({"w_torso": 0.01},
                           {"w_angular_momentum": 1e-2, "w_torso": 1.0, "w_posture": 1e-3}),
           "two_feet": ({"w_torso": 0.01},
                        {"w_angular_momentum": 1e-2, "w_torso": 0.01, "w_posture": 1e-3})}


def _wbc_tables(robot, geo: LegGeometry, gait: str) -> list[Table]:
    """``[wbc]``, ``[wbc.stance]``, ``[wbc.flight]``: biped3d's weights, gains scaled."""
    rate = math.sqrt(REF_LEG / geo.leg_length)  # sqrt(g / leg) over biped3d's
    source = "biped3d.toml" if gait == "alternating" else "biped3d_hop.toml"
    w = Table("wbc")
    for key, value in _WEIGHTS.items():
        if key == "w_posture" and geo.upper_joints:
            w.add(key, UPPER_BODY_POSTURE, f"{geo.upper_joints} actuated joints outside the legs, "
                  f"which only the posture task holds (biped3d, legs alone: {value:g})")
            continue
        w.add(key, value, f"dimensionless, as {source}")
    for key, value in _STIFFNESS.items():
        w.add(key, _round(value * rate ** 2), f"[1/s^2]: biped3d's {value:g} x g / leg over "
                                              f"biped3d's ({rate ** 2:.3f})")
    for key, value in _DAMPING.items():
        w.add(key, _round(value * rate), f"[1/s]: biped3d's {value:g} x sqrt(g / leg) over "
                                         f"biped3d's ({rate:.3f})")
    w.add("contact_ramp_time", _round(0.01 / rate), "[s]: biped3d's 0.01 s x sqrt(leg / g)")
    if gait == "alternating":
        for key, value in _YAW.items():
            scaled = value * (rate ** 2 if key.endswith("kp") else
                              rate if key.endswith("kd") else 1.0)
            w.add(key, _round(scaled), "biped3d.toml's yaw hold" + (
                ", gain scaled" if key.endswith(("kp", "kd")) else ""))
    friction = robot.mujoco.friction
    w.add("mu", math.floor(100 * 0.98 * friction / math.sqrt(2)) / 100,
          f"the QP's pyramid inside the plant's friction circle {friction:g} (/ sqrt 2, 2 % margin)")
    w.add("max_leg_force", _round(min(geo.force_bound, robot.max_leg_force)),
          f"[N]: what {geo.limiting_joint}'s torque limit holds at the posture (or "
          "robot.toml's max_leg_force)")
    w.add("eps_abs", 1e-7)
    w.add("max_iter", 1000)
    w.add("strict", False)
    stance, flight = (Table("wbc.stance"), Table("wbc.flight"))
    for table, values in zip((stance, flight), _PHASES[gait]):
        for key, value in values.items():
            table.add(key, value, f"as {source}")
    return [w, stance, flight]


# ----------------------------------------------------------------- the whole file
def tune(robot, gait: str = "alternating", overrides: Overrides | None = None) -> Tuned:
    """Tune a controller for ``robot`` (a :class:`~bid_wbc.robot.RobotModel`) and ``gait``;
    with ``overrides`` (:func:`bid_wbc.tune_overrides.load_overrides`) each of them replaces
    tune's value, its reason and tune's value in the comment, and the text is checked."""
    if gait not in GAITS:
        raise ConfigError("gait", gait, f"one of {', '.join(GAITS)}")
    geo = leg_geometry(robot)
    tuned = Tuned(text="")
    template = _template_table(robot, geo, gait, tuned)
    half_foot_moment = robot.mass * GRAVITY * geo.foot_length / 2
    if geo.foot_length > 0 and geo.ankle_limit < half_foot_moment:
        tuned.warnings.append(
            f"the ankles hold {geo.ankle_limit:.0f} N m, less than body weight x half the foot "
            f"length ({half_foot_moment:.0f} N m): the feet cannot balance the torso in stance")
    tables = [template, *_wbc_tables(robot, geo, gait)]
    command = f"bid-wbc tune {robot.name} --gait {gait}"
    if overrides is None:
        edit = "  Edit freely.\n"
    else:
        apply_overrides(tables, overrides, robot)
        command += f" --overrides {overrides.argument}"
        count = len(overrides.items)
        edit = "".join(f"\n# {line}" for line in textwrap.wrap(
            f"Except {count} hand override{'s' * (count != 1)} from {overrides.source}, each "
            "marked \"override:\" with its reason and tune's value.  Do not edit this file: "
            f"change {overrides.source} and regenerate it with `{command} --out FILE.toml`.",
            width=94, break_long_words=False, break_on_hyphens=False)) + "\n"
        tuned.notes.append(f"{count} override{'s' * (count != 1)} from {overrides.source} (each "
                           "with its reason in the file)")
    header = (f'description = "Tuned by {command}: BID template + '
              f'whole-body QP for {robot.name} ({robot.mass:.3f} kg)."\n\n'
              "# Every value follows from the robot's model (bid_wbc/tune.py): biped3d's hand-made\n"
              "# values (controllers/biped3d.toml) scaled by the leg length; the posture task's\n"
              "# reference is robot.toml's [posture]." + edit)
    tuned.text = header + "\n" + "\n".join(t.text() for t in tables)
    if overrides is not None:
        check_controller_text(tuned.text, robot, overrides.source)
    return tuned


def tuned_controller(robot, gait: str = "alternating",
                     overrides: Overrides | None = None) -> tuple[ControllerConfig, Tuned]:
    """The tuned controller, loaded in memory (no file), and its :class:`Tuned`."""
    tuned = tune(robot, gait, overrides)
    data = tomllib.loads(tuned.text)
    source = f"tuned for {robot.name}"
    config = ControllerConfig(name=f"{robot.name}_tuned",
                              template=template_from_table(data["template"], source),
                              wbc=data["wbc"], path=None)
    return config, tuned


def write_controller(tuned: Tuned, out: str | Path) -> Path:
    """Write ``tuned.text`` to ``out`` (a ``.toml`` file in an existing folder) whole."""
    path = Path(out)
    if path.is_dir():
        raise ConfigError("--out", str(out), "is a folder; give a file name ending in .toml")
    if path.suffix != ".toml":
        raise ConfigError("--out", str(out), "must end in .toml")
    if not path.parent.is_dir():
        raise ConfigError("--out", str(out), f"no such folder {path.parent}")
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(tuned.text)
    partial.replace(path)
    return path
