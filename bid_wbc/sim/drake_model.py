"""A Drake model built from the same URDF and ``robot.toml`` as the Pinocchio model, and the
mapping between the two state conventions (the Drake counterpart of
:mod:`bid_wbc.sim.mujoco_model`).

Needs the ``drake`` extra (``pip install -e '.[drake]'``); :func:`require_drake` says so in one
line (a :class:`~bid_wbc.errors.ConfigError` naming ``engine``) when it is missing.  Nothing
here imports pydrake at module level.

:func:`add_robot` adds a discrete ``MultibodyPlant`` (time step ``[drake] timestep``, 1 ms) and
its ``SceneGraph`` to a diagram builder.  Drake's URDF parser reads the links, joints,
inertias and joint limits; it adds the floating base itself (the URDF has no world joint); the
URDF has no transmissions, so one ``JointActuator`` per actuated joint is added in code
(Pinocchio's joint order, effort limit the robot's torque limit).  The URDF's own collision
geometry is dropped: each foot gets one sphere of radius ``[drake] contact_radius`` per contact
point of ``robot.toml`` (``robot.contact_points``, the bottom of the sphere at the point: the
URDF's 5 mm sole spheres of the shipped robots), the ground is a half space (plus the terrain's
boxes and cylinders, as in MuJoCo), and the robot's geometries never collide with one another
(only the feet touch the ground, as in MuJoCo).  Visual geometry is kept only on request
(``visual=True``, for Meshcat); its meshes are given as absolute files, so no ``package://``
lookup (PackageMap) is needed.

Contact model: Drake's **point contact** (``ContactModel.kPoint``) with the **lagged** convex
approximation (``[drake] approximation``), chosen deliberately:

* the controller's contact model is a set of points per sole, each with a force in a friction
  pyramid; point contact gives Drake the same points (one compliant sphere-ground pair each,
  Hunt & Crossley: f_n = k x (1 + d x_dot), regularised Coulomb friction), so the measured
  forces are the planned ones' counterparts point by point, as MuJoCo's are;
* hydroelastic contact needs a hydroelastic modulus and a volume mesh per geometry, and for
  5 mm spheres its pressure patch is a disc a few millimetres across: a point contact at a
  higher cost, with parameters the robot files do not have (Drake's default,
  ``hydroelastic_with_fallback``, would use point contact for spheres without hydroelastic
  properties anyway);
* lagged is Drake's default and the approximation its documentation prefers for robotics:
  convex (the SAP solver always converges: no failed step), Hunt & Crossley dissipation, and
  none of the O(dt) "gliding" of a sliding contact that ``sap`` and ``similar`` introduce; its
  weaker coupling of friction during impacts is the documented trade-off.  Measured here, the
  three hop alike (biped3d_hop, 4 s: apexes within 2 mm of 1.1 m, slip below 0.15 mm with
  each); ``[drake] approximation`` selects another.

The stiffness ``[drake] point_stiffness`` (1e6 N/m per sphere-ground pair; Drake combines the
two sides in series, so each side gets twice that) keeps the soles within 0.2 mm of the floor
under a 1500 N stance on 8 spheres; the dissipation (5 s/m) damps a landing without a bounce;
the friction is the ``[mujoco]`` one (0.8) unless ``[drake] friction`` says otherwise.

:class:`DrakeStateMap` converts states both ways (joints matched by name).
"""
from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError
from ..robot import RobotModel, absolute_meshes
from .plant import substeps_per_period as _substeps

GROUND = "ground"
INSTALL = "needs the drake extra: pip install -e '.[drake]' (or pip install drake)"


def drake_available() -> bool:
    """Whether pydrake can be imported."""
    try:
        import pydrake  # noqa: F401
    except ImportError:
        return False
    return True


def require_drake(field: str = "engine", value: object = "drake") -> None:
    """A one-line :class:`ConfigError` (``engine = 'drake': needs the drake extra: ...``) when
    pydrake is missing."""
    if not drake_available():
        raise ConfigError(field, value, INSTALL)


def _source(robot: RobotModel) -> str | None:
    return str(robot.toml_path) if robot.toml_path is not None else None


def substeps_per_period(robot: RobotModel, dt: float) -> int:
    """Number of Drake steps per control period ``dt`` [s] (:func:`bid_wbc.sim.plant.substeps_per_period`)."""
    return _substeps(robot.drake.timestep, dt, "drake", _source(robot))


def urdf_text(robot: RobotModel, visual: bool = False) -> str:
    """The URDF for Drake's parser: no ``<collision>`` (the plant adds the sole spheres), no
    ``<visual>`` unless ``visual`` (then every mesh file an absolute path), no MuJoCo tags."""
    root = ET.fromstring(robot.urdf_path.read_text())
    for tag in ("mujoco", "gazebo", "transmission"):
        for element in root.findall(tag):
            root.remove(element)
    for link in root.findall("link"):
        for element in link.findall("collision") + ([] if visual else link.findall("visual")):
            link.remove(element)
    absolute_meshes(root.findall(".//mesh"), robot.urdf_path, _source(robot))
    return ET.tostring(root, encoding="unicode")


class DrakeRobot(NamedTuple):
    """What :func:`add_robot` added to a diagram builder.

    Attributes:
        plant, scene_graph: the (finalized) ``MultibodyPlant`` and its ``SceneGraph``.
        instance: the robot's model instance.
        state_map: the :class:`DrakeStateMap` between Drake's state and Pinocchio's (q, v).
        base: the base (root link) body.
        foot_bodies: the (left, right) bodies that carry the sole spheres (``robot.foot_links``).
    """

    plant: object
    scene_graph: object
    instance: object
    state_map: "DrakeStateMap"
    base: object
    foot_bodies: tuple


def _material(settings, friction: float):
    """Proximity properties of one side of a contact pair: twice the pair's stiffness (Drake
    combines the two sides in series), the pair's dissipation and friction."""
    from pydrake.geometry import ProximityProperties
    from pydrake.multibody.plant import CoulombFriction

    properties = ProximityProperties()
    properties.AddProperty("material", "point_contact_stiffness", 2.0 * settings.point_stiffness)
    properties.AddProperty("material", "hunt_crossley_dissipation", settings.dissipation)
    properties.AddProperty("material", "relaxation_time", settings.relaxation_time)
    properties.AddProperty("material", "coulomb_friction", CoulombFriction(friction, friction))
    return properties


_APPROXIMATIONS = {"lagged": "kLagged", "similar": "kSimilar", "sap": "kSap"}


def add_robot(builder, robot: RobotModel, terrain=None, visual: bool = False,
              timestep: float | None = None) -> DrakeRobot:
    """Add ``robot`` as a discrete ``MultibodyPlant`` (and its ``SceneGraph``) to the
    ``DiagramBuilder`` ``builder``, with the ground (a half space at z = 0, or the terrain's
    floor, and the terrain's solids), the sole spheres and one actuator per actuated joint;
    finalized.  ``timestep``: the plant's step [s] (default ``robot.drake.timestep``)."""
    require_drake()
    from pydrake.geometry import (Box, CollisionFilterDeclaration, Cylinder, GeometrySet,
                                  HalfSpace, Sphere)
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import (AddMultibodyPlantSceneGraph, ContactModel,
                                         DiscreteContactApproximation)

    source = _source(robot)
    if robot.root_joint not in ("free_flyer", "fixed"):
        raise ConfigError("root_joint", robot.root_joint, "the Drake plant needs \"free_flyer\" "
                          "or \"fixed\"", source)
    settings = robot.drake
    friction = settings.friction if settings.friction is not None else robot.mujoco.friction
    plant, scene_graph = AddMultibodyPlantSceneGraph(
        builder, time_step=float(timestep if timestep is not None else settings.timestep))
    plant.set_contact_model(ContactModel.kPoint)
    plant.set_discrete_contact_approximation(
        getattr(DiscreteContactApproximation, _APPROXIMATIONS[settings.approximation]))
    plant.set_stiction_tolerance(settings.stiction_tolerance)
    parser = Parser(plant)
    try:
        instances = parser.AddModelsFromString(urdf_text(robot, visual), "urdf")
    except RuntimeError as exc:
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ConfigError("urdf", str(robot.urdf_path), f"Drake cannot read it ({reason})",
                          source) from None
    instance = instances[0]
    base = plant.GetBodyByName(robot.root_link, instance)
    if robot.root_joint == "fixed":
        plant.WeldFrames(plant.world_frame(), base.body_frame())

    # the sole spheres: one per contact point, its bottom at the point (foot frame's -z)
    material = _material(settings, friction)
    radius = settings.contact_radius
    pin_model, pin_data = robot.model, robot.model.createData()
    import pinocchio as pin

    pin.framesForwardKinematics(pin_model, pin_data, robot.neutral())
    foot_bodies = []
    robot_geometries = []
    for leg, link in enumerate(robot.foot_links):
        body = plant.GetBodyByName(link, instance)
        foot_bodies.append(body)
        link_pose = pin_data.oMf[pin_model.getFrameId(link)]
        for i, frame in enumerate(robot.contact_frames[leg]):
            pose = link_pose.actInv(pin_data.oMf[pin_model.getFrameId(frame)])
            centre = pose.translation + radius * pose.rotation[:, 2]
            robot_geometries.append(plant.RegisterCollisionGeometry(
                body, RigidTransform(centre), Sphere(radius), f"{link}_sphere_{i}", material))
    floor_z = 0.0 if terrain is None or terrain.is_flat else terrain.floor
    world = plant.world_body()
    plant.RegisterCollisionGeometry(world, HalfSpace.MakePose([0.0, 0.0, 1.0],
                                                              [0.0, 0.0, floor_z]),
                                    HalfSpace(), GROUND, material)
    if visual:
        plant.RegisterVisualGeometry(world, RigidTransform([0.0, 0.0, floor_z - 0.005]),
                                     Box(20.0, 20.0, 0.01), GROUND, [0.85, 0.85, 0.85, 1.0])
    if terrain is not None and not terrain.is_flat:
        for i, (kind, size, centre) in enumerate(terrain_solids(terrain)):
            shape = Box(*(2.0 * np.asarray(size))) if kind == "box" \
                else Cylinder(size[0], 2.0 * size[1])
            plant.RegisterCollisionGeometry(world, RigidTransform(centre), shape,
                                            f"terrain_{i}", material)
            if visual:
                plant.RegisterVisualGeometry(world, RigidTransform(centre), shape,
                                             f"terrain_{i}", [0.55, 0.6, 0.68, 1.0])

    # one actuator per actuated joint, in Pinocchio's order (the URDF has no transmissions)
    for name, limit in zip(robot.actuated_joints, robot.torque_limits):
        joint = plant.GetJointByName(name, instance)
        if joint.num_velocities() != 1:
            raise ConfigError("urdf", str(robot.urdf_path), f"joint {name!r}: the Drake plant "
                              "supports one-DOF (revolute, prismatic) joints only", source)
        plant.AddJointActuator(name, joint, float(limit) if np.isfinite(limit) else math.inf)
    plant.Finalize()
    # only the feet touch the ground: the robot's own geometries never collide with each other
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(robot_geometries)))
    return DrakeRobot(plant, scene_graph, instance, DrakeStateMap(robot, plant, instance), base,
                      tuple(foot_bodies))


TERRAIN_STEP_WIDTH = 4.0
"""Width across the path of a step of a steps terrain [m] (as in MuJoCo)."""


def terrain_solids(terrain) -> list[tuple[str, list[float], list[float]]]:
    """The terrain's solids as (kind "box" | "cylinder", half sizes (cylinder: radius, half
    height), centre), each from the floor (or a stone's void) up to its top: the MuJoCo
    plant's (:func:`~bid_wbc.sim.mujoco_model.add_terrain`)."""
    solids = []
    for x0, x1, h in terrain.steps:
        bottom = min(terrain.floor, h) - 0.05
        solids.append(("box", [(x1 - x0) / 2, TERRAIN_STEP_WIDTH / 2, (h - bottom) / 2],
                       [(x0 + x1) / 2, 0.0, (h + bottom) / 2]))
    for patch in terrain.patches:
        bottom = min(terrain.floor, patch.height) - 0.05
        centre = [patch.centre[0], patch.centre[1], (patch.height + bottom) / 2]
        half_depth = (patch.height - bottom) / 2
        if patch.radius is not None:
            solids.append(("cylinder", [patch.radius, half_depth], centre))
        else:
            solids.append(("box", [patch.half[0], patch.half[1], half_depth], centre))
    return solids


class DrakeStateMap:
    """Index arrays between Pinocchio's (q, v) and the plant's state x = [q_d, v_d].

    Drake's floating base is ``q_d = [(qw, qx, qy, qz), p, ...]``, ``v_d = [omega (world),
    p_dot (world, of the base origin), ...]``; Pinocchio's ``q = [p, (qx, qy, qz, qw), joints]``,
    ``v = [R^T p_dot, R^T omega, joint rates]``.  Joints are matched by name (Drake and
    Pinocchio may order them differently).  ``actuation`` is the permutation from Pinocchio's
    actuated joints to Drake's actuation vector.
    """

    def __init__(self, robot: RobotModel, plant, instance):
        pin_model = robot.model
        self.free = robot.root_joint == "free_flyer"
        self.nq, self.nv = pin_model.nq, pin_model.nv
        self.drake_nq, self.drake_nv = plant.num_positions(), plant.num_velocities()
        pin_q, pin_v, drake_q, drake_v = [], [], [], []
        for name in robot.actuated_joints:
            joint = pin_model.joints[pin_model.getJointId(name)]
            drake_joint = plant.GetJointByName(name, instance)
            if joint.nq != 1 or joint.nv != 1 or drake_joint.num_positions() != 1:
                raise ConfigError("urdf", str(robot.urdf_path), f"joint {name!r}: the Drake "
                                  "plant supports one-DOF (revolute, prismatic) joints only")
            pin_q.append(joint.idx_q)
            pin_v.append(joint.idx_v)
            drake_q.append(drake_joint.position_start())
            drake_v.append(drake_joint.velocity_start())
        self.free_q = self.free_v = 0
        if self.free:
            base = plant.GetBodyByName(robot.root_link, instance)
            self.free_q = base.floating_positions_start()
            self.free_v = base.floating_velocities_start_in_v()
        mapped = len(drake_v) + (6 if self.free else 0)
        if mapped != self.drake_nv:
            raise ConfigError("urdf", str(robot.urdf_path), f"Drake has {self.drake_nv} "
                              f"velocities, Pinocchio's joints map {mapped}")
        self.pin_q = np.array(pin_q, dtype=np.intp)
        self.pin_v = np.array(pin_v, dtype=np.intp)
        self.drake_q = np.array(drake_q, dtype=np.intp)
        self.drake_v = np.array(drake_v, dtype=np.intp) + self.drake_nq
        actuated = {plant.get_joint_actuator(index).joint().name(): k
                    for k, index in enumerate(plant.GetJointActuatorIndices())}
        self.actuation = np.array([actuated[name] for name in robot.actuated_joints],
                                  dtype=np.intp)
        self.nx = self.drake_nq + self.drake_nv

    @staticmethod
    def _rotation(w: float, x: float, y: float, z: float) -> np.ndarray:
        """The rotation matrix of the (normalised) quaternion w + xi + yj + zk."""
        n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        w, x, y, z = w * n, x * n, y * n, z * n
        return np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])

    def to_pinocchio(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio ``(q, v)`` of the plant's state ``x`` (the base quaternion normalised)."""
        q, v = np.empty(self.nq), np.empty(self.nv)
        if self.free:
            a, b = self.free_q, self.drake_nq + self.free_v
            w, qx, qy, qz = x[a:a + 4]
            n = 1.0 / math.sqrt(w * w + qx * qx + qy * qy + qz * qz)
            q[0:3] = x[a + 4:a + 7]
            q[3], q[4], q[5], q[6] = qx * n, qy * n, qz * n, w * n
            rotation_t = self._rotation(w, qx, qy, qz).T
            v[0:3] = rotation_t @ x[b + 3:b + 6]
            v[3:6] = rotation_t @ x[b:b + 3]
        q[self.pin_q] = x[self.drake_q]
        v[self.pin_v] = x[self.drake_v]
        return q, v

    def to_drake(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The plant's state ``x`` of a Pinocchio ``(q, v)``."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        x = np.zeros(self.nx)
        if self.free:
            a, b = self.free_q, self.drake_nq + self.free_v
            qx, qy, qz, w = q[3:7]
            x[a:a + 4] = (w, qx, qy, qz)
            x[a + 4:a + 7] = q[0:3]
            rotation = self._rotation(w, qx, qy, qz)
            x[b:b + 3] = rotation @ v[3:6]
            x[b + 3:b + 6] = rotation @ v[0:3]
        x[self.drake_q] = q[self.pin_q]
        x[self.drake_v] = v[self.pin_v]
        return x

    def to_actuation(self, tau: np.ndarray) -> np.ndarray:
        """Drake's actuation vector of torques in Pinocchio's actuated-joint order."""
        u = np.empty(len(self.actuation))
        u[self.actuation] = tau
        return u

    def from_actuation(self, u: np.ndarray) -> np.ndarray:
        """Torques in Pinocchio's actuated-joint order of Drake's actuation vector."""
        return np.asarray(u)[self.actuation]




def foot_contacts(contact_results, foot_indices: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Per foot (``foot_indices``: the two bodies' indices), whether a sphere of it touches the
    ground in ``contact_results`` and the total ground force on it (world [N])."""
    contact = np.zeros(2, dtype=bool)
    force = np.zeros((2, 3))
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        a, b = int(info.bodyA_index()), int(info.bodyB_index())
        f = info.contact_force()  # on body B, world frame
        for leg in (0, 1):
            if b == foot_indices[leg]:
                contact[leg] = True
                force[leg] += f
            elif a == foot_indices[leg]:
                contact[leg] = True
                force[leg] -= f
    return contact, force


class _QuietHalfSpace(logging.Filter):
    """Drops Drake's note that a rigid half space takes no part in deformable contact (there is
    no deformable body here)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "half spaces are not currently supported for deformable" not in record.getMessage()


logging.getLogger("drake").addFilter(_QuietHalfSpace())
