"""Load a robot (``robots/<name>/robot.toml`` + URDF) into Pinocchio.

One loader for every robot: the paper's point mass (URDF with a translation-only root) and, later,
free-flyer URDF humanoids.  ``robot.toml`` holds::

    urdf = "robot.urdf"                 # relative to robot.toml
    root_joint = "translation"          # "translation" | "free_flyer" (default) | "fixed"
    [contact]
    model = "massless_leg_point_foot"   # | "rigid_point_foot"
    foot_frames = { left = "left_foot", right = "right_foot" }
    leg_attachment = "base"             # frame the leg force acts on (massless legs only)
    mu = 1.0                            # friction coefficient [-], > 0
    max_leg_force = 10000.0             # [N], > 0
    [limits]                            # optional
    torque = { joint_name = 100.0 }     # [N m] (prismatic: [N]), > 0

The loader checks every key, every frame name (the error lists the frames that exist), and that
the mass matrix is finite and regular at the neutral configuration (a massless robot or a
free-flyer carrying a point mass without rotational inertia makes M singular, and Pinocchio's
dynamics then return NaN silently: DESIGN pitfall 9).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import BidError, ConfigError
from .resources import resolve
from .tomlio import check_keys, number, read_toml, take_table

ROOT_JOINTS = ("translation", "free_flyer", "fixed")
CONTACT_MODELS = ("massless_leg_point_foot", "rigid_point_foot")
LEGS = ("left", "right")
_ROOT_NV = {"translation": 3, "free_flyer": 6, "fixed": 0}
_UNBOUNDED = 1e300  # Pinocchio's "no effort limit" is 1.8e308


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

    # --------------------------------------------------------- point-mass state <-> (q, v)
    def configuration_from_com(self, com_pos: np.ndarray) -> np.ndarray:
        """Configuration q that puts the CoM at ``com_pos`` [m], joints at neutral.

        For the point mass (translation root) q is the CoM position itself.
        """
        self._need_floating_root("configuration_from_com")
        q = pin.neutral(self.model)
        q[:3] = np.asarray(com_pos, dtype=float) - self.com_neutral
        return q

    def velocity_from_com(self, com_vel: np.ndarray) -> np.ndarray:
        """Velocity v that moves the CoM with ``com_vel`` [m/s], joints at rest.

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


# ============================================================================ loader
def load_robot(name_or_path: str | Path = "point_mass_biped") -> RobotModel:
    """Load a shipped robot by name (``point_mass_biped``) or a ``robot.toml`` by path.

    Raises:
        ConfigError: naming the field for unknown keys, unknown frames (listing the frames that
            exist), non-positive ``mu`` / ``max_leg_force`` / torque limits, a missing or invalid
            URDF, or a mass matrix that is singular or not finite at the neutral configuration.
    """
    toml_path = resolve("robots", name_or_path)
    source = str(toml_path)
    data = read_toml(toml_path)
    check_keys(data, {"description", "urdf", "root_joint", "contact", "limits"}, "robot", source)

    urdf_name = data.get("urdf")
    if not isinstance(urdf_name, str) or not urdf_name:
        raise ConfigError("urdf", urdf_name, "required: path of the URDF file, relative to robot.toml",
                          source)
    urdf_path = (toml_path.parent / urdf_name).resolve()
    if not urdf_path.is_file():
        raise ConfigError("urdf", urdf_name, f"no such file ({urdf_path})", source)

    root_joint = data.get("root_joint", "free_flyer")
    if root_joint not in ROOT_JOINTS:
        raise ConfigError("root_joint", root_joint, f"one of {', '.join(ROOT_JOINTS)}", source)
    model = _build_model(urdf_path, root_joint, source)
    name = toml_path.parent.name if toml_path.name == "robot.toml" else toml_path.stem
    frames = tuple(frame.name for frame in model.frames)

    contact = take_table(data, "contact", source)
    check_keys(contact, {"model", "foot_frames", "leg_attachment", "mu", "max_leg_force"},
               "contact", source)
    contact_model = contact.get("model", "massless_leg_point_foot")
    if contact_model not in CONTACT_MODELS:
        raise ConfigError("contact.model", contact_model, f"one of {', '.join(CONTACT_MODELS)}",
                          source)
    feet = take_table(contact, "foot_frames", source)
    check_keys(feet, set(LEGS), "contact.foot_frames", source)
    foot_frames = tuple(_frame(feet.get(leg), f"contact.foot_frames.{leg}", frames, source)
                        for leg in LEGS)
    leg_attachment = None
    if contact_model == "massless_leg_point_foot":
        leg_attachment = _frame(contact.get("leg_attachment"), "contact.leg_attachment", frames,
                                source)
    elif "leg_attachment" in contact:
        raise ConfigError("contact.leg_attachment", contact["leg_attachment"],
                          "only used by model = \"massless_leg_point_foot\"", source)
    mu = number(contact, "mu", "contact", source, minimum=0.0, strict_min=True)
    max_leg_force = number(contact, "max_leg_force", "contact", source, minimum=0.0,
                           strict_min=True)

    root_nv = _ROOT_NV[root_joint]
    actuated = _actuated_joints(model, root_joint)
    limits = take_table(data, "limits", source, required=False)
    check_keys(limits, {"torque"}, "limits", source)
    torque_limits = _torque_limits(model, root_nv, actuated,
                                   take_table(limits, "torque", source, required=False), source)

    mass, com_neutral = _check_mass_matrix(model, urdf_name, source)
    return RobotModel(name=name, model=model, urdf_path=urdf_path, root_joint=root_joint,
                      contact_model=contact_model, foot_frames=foot_frames,  # type: ignore[arg-type]
                      leg_attachment=leg_attachment, mu=mu, max_leg_force=max_leg_force, mass=mass,
                      actuated_joints=actuated, torque_limits=torque_limits,
                      com_neutral=com_neutral, toml_path=toml_path)


def _build_model(urdf_path: Path, root_joint: str, source: str) -> pin.Model:
    try:
        if root_joint == "translation":
            return pin.buildModelFromUrdf(str(urdf_path), pin.JointModelTranslation())
        if root_joint == "free_flyer":
            return pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
        return pin.buildModelFromUrdf(str(urdf_path))
    except (ValueError, RuntimeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError("urdf", str(urdf_path), f"not a valid URDF ({reason})", source) from None


def _frame(value: object, field_name: str, frames: tuple[str, ...], source: str) -> str:
    if not isinstance(value, str) or value not in frames:
        raise ConfigError(field_name, value, f"unknown frame; frames: {', '.join(frames)}", source)
    return value


def _actuated_joints(model: pin.Model, root_joint: str) -> tuple[str, ...]:
    first = 2 if root_joint != "fixed" else 1  # joint 0 is the universe, 1 the root
    return tuple(model.names[j] for j in range(first, model.njoints))


def _torque_limits(model: pin.Model, root_nv: int, actuated: tuple[str, ...], table: dict,
                   source: str) -> np.ndarray:
    limits = np.array(model.effortLimit[root_nv:], dtype=float)
    limits[(limits <= 0.0) | (limits >= _UNBOUNDED)] = np.inf
    for joint, value in table.items():
        field_name = f"limits.torque.{joint}"
        if joint not in actuated:
            raise ConfigError(field_name, value,
                              f"unknown actuated joint; joints: {', '.join(actuated) or 'none'}",
                              source)
        joint_model = model.joints[model.getJointId(joint)]
        if joint_model.nv != 1:
            raise ConfigError(field_name, value, "limits need a one-DOF joint", source)
        limits[joint_model.idx_v - root_nv] = number(table, joint, "limits.torque", source,
                                                     minimum=0.0, strict_min=True)
    return limits


def _check_mass_matrix(model: pin.Model, urdf_name: str, source: str) -> tuple[float, np.ndarray]:
    """Total mass and neutral CoM; raise if M(q0) is not finite or not regular (pitfall 9)."""
    data = model.createData()
    q0 = pin.neutral(model)
    mass_matrix = pin.crba(model, data, q0)
    mass_matrix = np.triu(mass_matrix) + np.triu(mass_matrix, 1).T
    if not np.all(np.isfinite(mass_matrix)):
        raise ConfigError("urdf", urdf_name, "mass matrix at the neutral configuration is not finite",
                          source)
    total_mass = float(sum(inertia.mass for inertia in model.inertias))
    if model.nv:
        eigenvalues = np.linalg.eigvalsh(mass_matrix)
        if not eigenvalues[0] > 1e-10 * max(1.0, eigenvalues[-1]):
            raise ConfigError(
                "urdf", urdf_name,
                f"mass matrix is singular at the neutral configuration (smallest eigenvalue "
                f"{eigenvalues[0]:.3g}): give every moving link a <inertial> with mass > 0 and, "
                "under a rotating joint, a regular rotational inertia (DESIGN pitfall 9)", source)
    if not total_mass > 0:
        raise ConfigError("urdf", urdf_name, "total mass must be > 0", source)
    com = np.array(pin.centerOfMass(model, data, q0))
    return total_mass, com
