"""The loaded robot: :class:`RobotModel` (the Pinocchio model plus the contact description of
``robot.toml``), its vocabulary (root joints, contact models, legs) and posture angles.

:func:`bid_wbc.robot.load_robot` builds one from ``robot.toml``; the methods map the point-mass
state (CoM position and velocity) to a configuration and velocity (q, v) and back.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import BidError, ConfigError
from ..tomlio import finite_float
from .drake_settings import DrakeSettings
from .mujoco_settings import MujocoSettings

ROOT_JOINTS = ("translation", "free_flyer", "fixed")
CONTACT_MODELS = ("massless_leg_point_foot", "rigid_point_foot", "rigid_foot")
LEGS = ("left", "right")
_ROOT_NV = {"translation": 3, "free_flyer": 6, "fixed": 0}


def _empty_points() -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((0, 3)), np.zeros((0, 3))


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A loaded robot: the Pinocchio model plus the contact description of ``robot.toml``.

    Attributes:
        name: robot name (folder name of ``robot.toml``).
        model: the Pinocchio model (root joint included).
        urdf_path: the URDF file.
        root_joint: "translation" | "free_flyer" | "fixed".
        contact_model: "massless_leg_point_foot" | "rigid_point_foot".
        foot_frames: frame names of the (left, right) feet.
        leg_attachment: frame the massless leg pushes on (the CoM body of the point mass).
        mu: friction coefficient [-].
        max_leg_force: largest force of one leg [N].
        mass: total mass [kg].
        actuated_joints: names of the actuated joints (all joints after the root).
        torque_limits: (n_actuated,) symmetric limits [N m] / [N]; ``inf`` when unbounded.
        com_neutral: (3,) CoM position at the neutral configuration [m].
        toml_path: the ``robot.toml`` read (None when built in code).
        contact_frames: per foot (left, right), names of the frames of its contact points (added
            to the model by the loader: ``<foot frame>_c<i>``; rigid_point_foot: the foot frame
            itself; massless legs: none).
        contact_points: per foot, (k, 3) positions of those points in the foot frame [m].
        foot_links: per foot, the URDF link that carries the foot frame and its collision
            geometry (the MuJoCo body whose contacts are that foot's contacts).
        root_link: the URDF's root link (the base).
        posture: (nq,) reference configuration: neutral with the ``[posture]`` joint angles, base
            at the origin with identity orientation (None in the constructor: neutral).
        mujoco: the ``[mujoco]`` settings of the MuJoCo plant.
        drake: the ``[drake]`` settings of the Drake plant (friction resolved: the
            ``[mujoco]`` one unless the table sets its own).
        com_posture: (3,) CoM position at ``posture`` [m] (computed).
    """

    name: str
    model: pin.Model = field(repr=False)
    urdf_path: Path
    root_joint: str
    contact_model: str
    foot_frames: tuple[str, str]
    leg_attachment: str | None
    mu: float
    max_leg_force: float
    mass: float
    actuated_joints: tuple[str, ...]
    torque_limits: np.ndarray
    com_neutral: np.ndarray
    toml_path: Path | None = field(default=None)
    contact_frames: tuple[tuple[str, ...], tuple[str, ...]] = ((), ())
    contact_points: tuple[np.ndarray, np.ndarray] = field(default_factory=_empty_points)
    foot_links: tuple[str, str] = ("", "")
    root_link: str = ""
    posture: np.ndarray | None = field(default=None, repr=False)
    mujoco: MujocoSettings = field(default_factory=MujocoSettings)
    drake: DrakeSettings = field(default_factory=DrakeSettings)
    com_posture: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        posture = pin.neutral(self.model) if self.posture is None else np.array(self.posture, float)
        if posture.shape != (self.model.nq,):
            raise ConfigError("posture", posture.shape, f"must have nq = {self.model.nq} entries")
        object.__setattr__(self, "posture", posture)
        com = pin.centerOfMass(self.model, self.model.createData(), posture)
        object.__setattr__(self, "com_posture", np.array(com))

    # ----------------------------------------------------------------- sizes and names
    @property
    def nq(self) -> int:
        """Size of the configuration q."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Size of the velocity v (and of v_dot)."""
        return self.model.nv

    @property
    def root_nv(self) -> int:
        """Number of unactuated (root) velocity coordinates: 3, 6 or 0."""
        return _ROOT_NV[self.root_joint]

    @property
    def n_actuated(self) -> int:
        """Number of actuated velocity coordinates (torque variables of the QP)."""
        return self.model.nv - self.root_nv

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of all frames of the model."""
        return tuple(frame.name for frame in self.model.frames)

    def foot_frame(self, leg: str) -> str:
        """Frame name of the foot of ``leg`` ("left" or "right")."""
        if leg not in LEGS:
            raise ConfigError("leg", leg, f"one of {', '.join(LEGS)}")
        return self.foot_frames[LEGS.index(leg)]

    def contact_frame_names(self, leg: str) -> tuple[str, ...]:
        """Frame names of the contact points of the foot of ``leg`` ("left" or "right")."""
        self.foot_frame(leg)
        return self.contact_frames[LEGS.index(leg)]

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of ``name``; a :class:`ConfigError` lists the existing frames."""
        if not self.model.existFrame(name):
            raise ConfigError("frame", name, f"unknown frame; frames: {', '.join(self.frame_names)}")
        return self.model.getFrameId(name)

    def new_data(self) -> pin.Data:
        """A fresh Pinocchio ``Data`` for this model (one per thread / controller)."""
        return self.model.createData()

    def neutral(self) -> np.ndarray:
        """Neutral configuration q0 (root at the world origin, identity orientation)."""
        return pin.neutral(self.model)

    def with_posture(self, angles, prefix: str = "posture.joints",
                     source: str | None = None) -> "RobotModel":
        """A copy whose posture (the initial pose and the posture task's reference) has the
        joint angles [rad] of ``angles`` ((joint, angle) pairs or a mapping) over this one's;
        errors name ``<prefix>.<joint>`` (e.g. a controller's ``wbc.posture``)."""
        if hasattr(angles, "items"):
            angles = angles.items()
        angles = tuple(angles)
        if not angles:
            return self
        q = _set_angles(self.model, self.actuated_joints, self.posture.copy(), angles, prefix,
                        source)
        return replace(self, posture=q)

    # --------------------------------------------------------- point-mass state <-> (q, v)
    def configuration_from_com(self, com_pos: np.ndarray) -> np.ndarray:
        """Configuration q that puts the CoM at ``com_pos`` [m], joints at the posture.

        The base keeps the posture's orientation (identity) and is translated so that the CoM is
        exactly at ``com_pos``.  For the point mass (translation root) q is the CoM position.
        """
        self._need_floating_root("configuration_from_com")
        q = self.posture.copy()
        q[:3] += np.asarray(com_pos, dtype=float) - self.com_posture
        return q

    def velocity_from_com(self, com_vel: np.ndarray) -> np.ndarray:
        """Velocity v that moves the CoM with ``com_vel`` [m/s], joints at rest (the base
        translates with the CoM velocity).

        Exact at the configurations of :meth:`configuration_from_com` (identity orientation).
        """
        self._need_floating_root("velocity_from_com")
        v = np.zeros(self.model.nv)
        v[:3] = com_vel
        return v

    def state_from_com(self, com_pos: np.ndarray, com_vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` for a CoM position [m] and velocity [m/s] (see the two methods above)."""
        return self.configuration_from_com(com_pos), self.velocity_from_com(com_vel)

    def com_position(self, q: np.ndarray) -> np.ndarray:
        """CoM position [m] at configuration ``q`` (allocates a Data; not for the tick loop)."""
        return np.array(pin.centerOfMass(self.model, self.model.createData(), np.asarray(q, float)))

    def _need_floating_root(self, what: str) -> None:
        if self.root_joint == "fixed":
            raise BidError(f"{what}: robot {self.name!r} has a fixed root; its CoM cannot be placed")


def _set_angles(model: pin.Model, actuated: tuple[str, ...], q: np.ndarray, angles,
                prefix: str, source: str | None) -> np.ndarray:
    """``q`` with each (joint, angle [rad]) of ``angles`` set; each joint must be an actuated
    one-DOF joint and its angle within the URDF's limits (errors name ``<prefix>.<joint>``)."""
    for joint, value in angles:
        field_name = f"{prefix}.{joint}"
        if joint not in actuated:
            raise ConfigError(field_name, value,
                              f"unknown actuated joint; joints: {', '.join(actuated) or 'none'}",
                              source)
        joint_model = model.joints[model.getJointId(joint)]
        if joint_model.nq != 1:
            raise ConfigError(field_name, value, "a posture angle needs a one-DOF joint", source)
        lower = model.lowerPositionLimit[joint_model.idx_q]
        upper = model.upperPositionLimit[joint_model.idx_q]
        q[joint_model.idx_q] = finite_float(value, field_name, source, minimum=float(lower),
                                            maximum=float(upper))
    return q
