"""A MuJoCo model built from the same URDF and ``robot.toml`` as the Pinocchio model, and the
mapping between the two state conventions.

:func:`build_mujoco_model` reads the URDF with ``mujoco.MjSpec`` (``package://`` and relative
mesh paths rewritten to absolute files; static bodies kept as their own bodies; masses and
inertias only from the URDF's ``<inertial>`` elements, never from geometry), adds a free joint
on the root link (``root_joint = "free_flyer"``), a floor plane at z = 0, one torque motor per
actuated joint in Pinocchio's joint order (gear 1, ctrlrange +- the torque limit) and the
``[mujoco]`` contact and solver settings.  Only the feet's collision geometry touches the floor:
every other geom neither collides nor adds mass.

:class:`StateMap` converts states both ways.  Pinocchio's free flyer is
``q = [p, (qx, qy, qz, qw), joints]``, ``v = [R^T p_dot, omega_body, joint rates]``; MuJoCo's free
joint is ``qpos = [p, (qw, qx, qy, qz), ...]``, ``qvel = [p_dot (world), omega_body, ...]``.
Joints are matched by name (the two parsers may order them differently).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from ..errors import ConfigError
from ..robot import RobotModel, absolute_meshes
from .plant import substeps_per_period as _substeps

_INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
_CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
FLOOR = "floor"
ROOT_FREE_JOINT = "root_free_joint"


def substeps_per_period(robot: RobotModel, dt: float) -> int:
    """Number of MuJoCo steps per control period ``dt`` [s] (:func:`bid_wbc.sim.plant.substeps_per_period`)."""
    return _substeps(robot.mujoco.timestep, dt, "mujoco", _source(robot))


def _source(robot: RobotModel) -> str | None:
    return str(robot.toml_path) if robot.toml_path is not None else None


def _urdf_text(robot: RobotModel) -> str:
    """The URDF with every mesh filename replaced by its absolute path."""
    text = robot.urdf_path.read_text()
    root = ET.fromstring(text)
    meshes = root.findall(".//mesh")
    if not meshes:
        return text
    absolute_meshes(meshes, robot.urdf_path, _source(robot))
    return ET.tostring(root, encoding="unicode")


def build_mujoco_model(robot: RobotModel, dt: float, terrain=None,
                       floor_height: float | None = None) -> tuple[mujoco.MjModel, int]:
    """The MuJoCo model of ``robot`` and the number of MuJoCo steps per control period ``dt``.

    ``terrain``: a :class:`bid_wbc.terrain.Terrain` added to the world as geometry touched by
    the feet like the floor (:func:`add_terrain`); None or flat: the floor plane at z = 0.
    ``floor_height`` [m]: also the same ground this much higher, for a floor change
    (:mod:`bid_wbc.sim.mujoco_floor`; the feet touch only the old ground at first).

    Raises:
        ConfigError: ``mujoco.timestep`` when ``dt`` is not a whole multiple of it; ``root_joint``
            for a translation-only root (a point mass has no MuJoCo plant); ``urdf`` when MuJoCo
            cannot compile the file (one line).
    """
    source = _source(robot)
    substeps = substeps_per_period(robot, dt)
    if robot.root_joint not in ("free_flyer", "fixed"):
        raise ConfigError("root_joint", robot.root_joint, "the MuJoCo plant needs \"free_flyer\" "
                          "or \"fixed\"", source)
    settings = robot.mujoco
    try:
        spec = mujoco.MjSpec.from_string(_urdf_text(robot))
    except (ValueError, RuntimeError) as exc:
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ConfigError("urdf", str(robot.urdf_path), f"MuJoCo cannot read it ({reason})",
                          source) from None
    spec.compiler.fusestatic = False  # jointless links keep their own bodies (foot frames)
    spec.compiler.discardvisual = False
    # masses only from <inertial>: a link without one has none, as in Pinocchio
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = settings.timestep
    spec.option.integrator = _INTEGRATORS[settings.integrator]
    spec.option.cone = _CONES[settings.cone]
    spec.option.impratio = settings.impratio

    root_body = spec.body(robot.root_link)
    if robot.root_joint == "free_flyer":
        root_body.add_freejoint(name=ROOT_FREE_JOINT)

    feet = set(robot.foot_links)
    friction = [settings.friction, 0.005, 0.0001]
    for geom in spec.geoms:
        is_collision = geom.contype != 0 or geom.conaffinity != 0
        geom.mass = 0.0
        geom.density = 0.0
        if is_collision and geom.parent.name in feet:
            geom.contype, geom.conaffinity = 1, 0  # touches the floor only (not the other foot)
            geom.condim = 3
            geom.friction = friction
            geom.solref = list(settings.solref)
            geom.solimp = list(settings.solimp) + [0.5, 2.0][len(settings.solimp) - 3:]
        else:
            geom.contype, geom.conaffinity = 0, 0
    ground = dict(contype=0, conaffinity=1, condim=3, friction=friction,
                  solref=list(settings.solref),
                  solimp=list(settings.solimp) + [0.5, 2.0][len(settings.solimp) - 3:])
    floor_z = 0.0 if terrain is None or terrain.is_flat else terrain.floor
    spec.worldbody.add_geom(name=FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05],
                            pos=[0.0, 0.0, floor_z], rgba=[0.85, 0.85, 0.85, 1.0], **ground)
    if terrain is not None and not terrain.is_flat:
        add_terrain(spec, terrain, ground)
    if floor_height is not None:
        from .mujoco_floor import add_changed_floor

        add_changed_floor(spec, terrain, floor_height, ground, add_terrain)
    for joint, limit in zip(robot.actuated_joints, robot.torque_limits):
        limited = bool(np.isfinite(limit))
        spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          gear=[1.0, 0, 0, 0, 0, 0],
                          ctrllimited=(mujoco.mjtLimited.mjLIMITED_TRUE if limited
                                       else mujoco.mjtLimited.mjLIMITED_FALSE),
                          ctrlrange=[-float(limit), float(limit)] if limited else [0.0, 0.0])
    try:
        model = spec.compile()
    except (ValueError, RuntimeError) as exc:
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ConfigError("urdf", str(robot.urdf_path), f"MuJoCo cannot compile it ({reason})",
                          source) from None
    return model, substeps


TERRAIN_STEP_WIDTH = 4.0
"""Width across the path of a step of a steps terrain in MuJoCo [m]."""


def add_terrain(spec: mujoco.MjSpec, terrain, contact: dict, prefix: str = "terrain_") -> int:
    """Add ``terrain``'s solids to ``spec``'s world (``<prefix><i>``, each from the floor (or a
    stone's void) up to its top) with the floor's ``contact`` settings; returns their number.
    Steps become boxes across the path, stones cylinders or boxes, boxes boxes."""
    solids = []  # (type, size, centre)
    box, cylinder = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER
    for x0, x1, h in terrain.steps:
        bottom = min(terrain.floor, h) - 0.05
        solids.append((box, [(x1 - x0) / 2, TERRAIN_STEP_WIDTH / 2, (h - bottom) / 2],
                       [(x0 + x1) / 2, 0.0, (h + bottom) / 2]))
    for patch in terrain.patches:
        bottom = min(terrain.floor, patch.height) - 0.05
        centre = [patch.centre[0], patch.centre[1], (patch.height + bottom) / 2]
        half_depth = (patch.height - bottom) / 2
        if patch.radius is not None:
            solids.append((cylinder, [patch.radius, half_depth, 0.0], centre))
        else:
            solids.append((box, [patch.half[0], patch.half[1], half_depth], centre))
    for i, (kind, size, centre) in enumerate(solids):
        spec.worldbody.add_geom(name=f"{prefix}{i}", type=kind, size=size, pos=centre,
                                rgba=[0.55, 0.6, 0.68, 1.0], **contact)
    return len(solids)


class StateMap:
    """Index arrays between Pinocchio's (q, v) and MuJoCo's (qpos, qvel), built once.

    Pinocchio joint order is the robot's; MuJoCo joints are found by name.  ``to_pinocchio`` and
    ``to_mujoco`` accept ``out`` arrays so the tick loop does not allocate.
    """

    def __init__(self, robot: RobotModel, model: mujoco.MjModel):
        pin_model = robot.model
        self.free = robot.root_joint == "free_flyer"
        self.nq, self.nv = pin_model.nq, pin_model.nv
        self.mj_nq, self.mj_nv = model.nq, model.nv
        pin_q, pin_v, mj_q, mj_v = [], [], [], []
        mapped = set()
        for name in robot.actuated_joints:
            joint = pin_model.joints[pin_model.getJointId(name)]
            mj_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if mj_id < 0:
                raise ConfigError("urdf", str(robot.urdf_path),
                                  f"joint {name!r} has no MuJoCo counterpart")
            if joint.nq != 1 or joint.nv != 1 or int(model.jnt_type[mj_id]) not in (
                    int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                raise ConfigError("urdf", str(robot.urdf_path), f"joint {name!r}: the MuJoCo plant "
                                  "supports one-DOF (revolute, prismatic) joints only")
            pin_q.append(joint.idx_q)
            pin_v.append(joint.idx_v)
            mj_q.append(model.jnt_qposadr[mj_id])
            mj_v.append(model.jnt_dofadr[mj_id])
            mapped.add(mj_id)
        self.free_qadr = self.free_vadr = 0
        if self.free:
            free_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, ROOT_FREE_JOINT)
            self.free_qadr = int(model.jnt_qposadr[free_id])
            self.free_vadr = int(model.jnt_dofadr[free_id])
            mapped.add(free_id)
        if len(mapped) != model.njnt:
            extra = [model.joint(j).name for j in range(model.njnt) if j not in mapped]
            raise ConfigError("urdf", str(robot.urdf_path),
                              f"MuJoCo joints without a Pinocchio counterpart: {extra}")
        self.pin_q = np.array(pin_q, dtype=np.intp)
        self.pin_v = np.array(pin_v, dtype=np.intp)
        self.mj_q = np.array(mj_q, dtype=np.intp)
        self.mj_v = np.array(mj_v, dtype=np.intp)
        self._rot = np.zeros(9)
        # to_pinocchio as one gather each: q[i] = qpos[q_from[i]], v[i] = qvel[v_from[i]] (the
        # free flyer's linear velocity, rotated into the base frame, then overwrites v[0:3])
        q_from, v_from = np.zeros(self.nq, dtype=np.intp), np.zeros(self.nv, dtype=np.intp)
        if self.free:
            a, b = self.free_qadr, self.free_vadr
            q_from[0:7] = (a, a + 1, a + 2, a + 4, a + 5, a + 6, a + 3)
            v_from[0:6] = range(b, b + 6)
        q_from[self.pin_q] = self.mj_q
        v_from[self.pin_v] = self.mj_v
        self._q_from, self._v_from = q_from, v_from

    def _rotation(self, quat_wxyz: np.ndarray) -> np.ndarray:
        mujoco.mju_quat2Mat(self._rot, quat_wxyz)
        return self._rot.reshape(3, 3)

    def to_pinocchio(self, qpos: np.ndarray, qvel: np.ndarray, q: np.ndarray | None = None,
                     v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio ``(q, v)`` of a MuJoCo state (written into ``q``, ``v`` when given)."""
        q = qpos.take(self._q_from) if q is None else qpos.take(self._q_from, out=q)
        v = qvel.take(self._v_from) if v is None else qvel.take(self._v_from, out=v)
        if self.free:
            a, b = self.free_qadr, self.free_vadr
            np.dot(self._rotation(qpos[a + 3:a + 7]).T, qvel[b:b + 3], out=v[0:3])
        return q, v

    def to_mujoco(self, q: np.ndarray, v: np.ndarray, qpos: np.ndarray | None = None,
                  qvel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo ``(qpos, qvel)`` of a Pinocchio state (written into ``qpos``, ``qvel`` when
        given)."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        qpos = np.zeros(self.mj_nq) if qpos is None else qpos
        qvel = np.zeros(self.mj_nv) if qvel is None else qvel
        if self.free:
            a, b = self.free_qadr, self.free_vadr
            qpos[a:a + 3] = q[0:3]
            qpos[a + 3] = q[6]
            qpos[a + 4:a + 7] = q[3:6]
            qvel[b:b + 3] = self._rotation(qpos[a + 3:a + 7]) @ v[0:3]
            qvel[b + 3:b + 6] = v[3:6]
        qpos[self.mj_q] = q[self.pin_q]
        qvel[self.mj_v] = v[self.pin_v]
        return qpos, qvel

    def velocity_matrix(self, qpos: np.ndarray) -> np.ndarray:
        """(nv, nv) matrix T with ``v = T qvel`` at ``qpos`` (so ``M_mujoco = T^T M_pin T``)."""
        transform = np.zeros((self.nv, self.mj_nv))
        if self.free:
            a, b = self.free_qadr, self.free_vadr
            transform[0:3, b:b + 3] = self._rotation(qpos[a + 3:a + 7]).T
            transform[3:6, b + 3:b + 6] = np.eye(3)
        transform[self.pin_v, self.mj_v] = 1.0
        return transform
