"""Load a robot (``robots/<name>/robot.toml`` + URDF) into Pinocchio.

One loader for every robot: the paper's point mass (URDF with a translation-only root) and
free-flyer URDF bipeds.  ``robot.toml`` holds::

    urdf = "robot.urdf"                 # relative to robot.toml, or a file of an installed package:
    # urdf = { package = "example-robot-data", path = "robots/g1_description/urdf/g1.urdf" }
    root_joint = "translation"          # "translation" | "free_flyer" (default) | "fixed"
    [frames]                            # optional: extra frames, e.g. a sole centre
    left_sole = { parent = "left_ankle_roll_link", xyz = [0.035, 0.0, -0.035], rpy = [0, 0, 0] }
    [contact]
    model = "massless_leg_point_foot"   # | "rigid_point_foot" | "rigid_foot"
    foot_frames = { left = "left_foot", right = "right_foot" }
    leg_attachment = "base"             # frame the leg force acts on (massless legs only)
    points = { left = [[0.1, 0.04, 0.0], ...], right = [...] }   # rigid_foot only, optional
    mu = 1.0                            # friction coefficient [-], > 0
    max_leg_force = 10000.0             # [N], > 0
    [limits]                            # optional
    torque = { joint_name = 100.0 }     # [N m] (prismatic: [N]), > 0
    [posture]                           # optional
    joints = { knee = 0.7 }             # [rad] reference angles, others 0
    [mujoco]                            # optional, the MuJoCo plant (bid_wbc.sim.mujoco_model)
    timestep = 0.001                    # [s]
    friction = 0.8
    solref = [0.01, 1.0]
    solimp = [0.9, 0.95, 0.001]
    integrator = "implicitfast"
    cone = "pyramidal"
    impratio = 1.0

A URDF named by ``{ package, path }`` is looked up as ``<share>/<package>/<path>`` in the share
folders of :func:`package_share_dirs` (``BID_WBC_PACKAGE_PATH``, the environment's
``cmeel.prefix/share`` (pip wheels such as ``example-robot-data``), ``<sys.prefix>/share``,
``AMENT_PREFIX_PATH``, ``ROS_PACKAGE_PATH``); its ``package://`` meshes are found the same way.
``[frames]`` adds fixed frames (``<name> = { parent = <link or frame>, xyz = [m], rpy = [rad] }``)
before the contact frames are resolved, so a foot frame can be put at a sole centre the URDF has
no link for.

Contact models: ``massless_leg_point_foot`` (the paper's massless legs), ``rigid_point_foot``
(one contact point at the foot frame's origin) and ``rigid_foot`` (each foot is a rigid set of
contact points: the sole corners of a flat foot, the one point of a point foot; by default the
bottom points of the collision spheres of the link that carries the foot frame).  The loader adds
one Pinocchio frame per contact point (``<foot frame>_c<i>``).

The loader checks every key, every frame and joint name (the error lists the names that exist),
the URDF itself before Pinocchio reads it (XML syntax, links and joints, an ``<inertial>`` with
mass > 0 on every moving link, no collision geometry on massless fixed links, mesh files that
exist, a finite mass >= 0 on every ``<inertial>``), and that the mass matrix is finite and
regular at the neutral configuration: a massless robot, or a free-flyer carrying a point mass
without rotational inertia, makes M singular, and Pinocchio's forward dynamics then return NaN
without an error.
"""
from __future__ import annotations

import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import BidError, ConfigError
from .resources import resolve
from .tomlio import check_keys, finite_float, number, read_toml, take_table

ROOT_JOINTS = ("translation", "free_flyer", "fixed")
CONTACT_MODELS = ("massless_leg_point_foot", "rigid_point_foot", "rigid_foot")
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
CONES = ("pyramidal", "elliptic")
LEGS = ("left", "right")
_ROOT_NV = {"translation": 3, "free_flyer": 6, "fixed": 0}
_UNBOUNDED = 1e300  # Pinocchio's "no effort limit" is 1.8e308


@dataclass(frozen=True)
class MujocoSettings:
    """The ``[mujoco]`` table of ``robot.toml``: how the MuJoCo plant simulates the robot.

    Attributes:
        timestep: MuJoCo step [s]; the control period must be a whole multiple of it.
        friction: sliding friction coefficient of the feet and the floor [-].
        solref: contact (timeconst [s], dampratio [-]) (or (-stiffness, -damping)).
        solimp: contact impedance (dmin, dmax, width [m][, midpoint, power]).
        integrator: one of MuJoCo's integrators ("Euler", "RK4", "implicit", "implicitfast").
        cone: friction cone, "pyramidal" or "elliptic".
        impratio: ratio of MuJoCo's frictional to normal constraint impedance [-]; > 1 makes
            friction harder (with the default 1 a loaded foot creeps sideways: soft contacts
            let it slide in proportion to the tangential force).
    """

    timestep: float = 0.001
    friction: float = 0.8
    solref: tuple[float, ...] = (0.01, 1.0)
    solimp: tuple[float, ...] = (0.9, 0.95, 0.001)
    integrator: str = "implicitfast"
    cone: str = "pyramidal"
    impratio: float = 1.0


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


# ============================================================================ loader
def load_robot(name_or_path: str | Path = "point_mass_biped") -> RobotModel:
    """Load a shipped robot by name (``point_mass_biped``, ``biped3d``) or a ``robot.toml`` by path.

    Raises:
        ConfigError: naming the field for unknown keys, unknown frames or joints (listing the
            ones that exist), non-positive ``mu`` / ``max_leg_force`` / torque limits, a missing
            or invalid URDF (with the link or file at fault), contact points that are missing or
            not finite, invalid ``[posture]`` / ``[mujoco]`` values, or a mass matrix that is
            singular or not finite at the neutral configuration.
    """
    toml_path = resolve("robots", name_or_path)
    source = str(toml_path)
    data = read_toml(toml_path)
    check_keys(data, {"description", "urdf", "root_joint", "frames", "contact", "limits",
                      "posture", "mujoco"}, "robot", source)

    urdf_name, urdf_path = _urdf_file(data.get("urdf"), toml_path, source)

    root_joint = data.get("root_joint", "free_flyer")
    if root_joint not in ROOT_JOINTS:
        raise ConfigError("root_joint", root_joint, f"one of {', '.join(ROOT_JOINTS)}", source)
    urdf = inspect_urdf(urdf_path, urdf_name, source)
    model = _build_model(urdf_path, root_joint, source)
    name = toml_path.parent.name if toml_path.name == "robot.toml" else toml_path.stem
    _add_frames(model, take_table(data, "frames", source, required=False), source)
    frames = tuple(frame.name for frame in model.frames)

    contact = take_table(data, "contact", source)
    check_keys(contact, {"model", "foot_frames", "leg_attachment", "points", "mu", "max_leg_force"},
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
    foot_links = tuple(_carrier_link(model, urdf, foot) for foot in foot_frames)
    if "points" in contact and contact_model != "rigid_foot":
        raise ConfigError("contact.points", contact["points"], "only used by model = \"rigid_foot\"",
                          source)
    contact_frames, contact_points = _contact_points(model, urdf, contact_model, foot_frames,
                                                     foot_links, contact, frames, source)

    root_nv = _ROOT_NV[root_joint]
    actuated = _actuated_joints(model, root_joint)
    limits = take_table(data, "limits", source, required=False)
    check_keys(limits, {"torque"}, "limits", source)
    torque_limits = _torque_limits(model, root_nv, actuated,
                                   take_table(limits, "torque", source, required=False), source)
    posture = _posture(model, actuated, take_table(data, "posture", source, required=False), source)
    mujoco = _mujoco_settings(take_table(data, "mujoco", source, required=False), source)

    mass, com_neutral = _check_mass_matrix(model, urdf_name, source)
    return RobotModel(name=name, model=model, urdf_path=urdf_path, root_joint=root_joint,
                      contact_model=contact_model, foot_frames=foot_frames,  # type: ignore[arg-type]
                      leg_attachment=leg_attachment, mu=mu, max_leg_force=max_leg_force, mass=mass,
                      actuated_joints=actuated, torque_limits=torque_limits,
                      com_neutral=com_neutral, toml_path=toml_path,
                      contact_frames=contact_frames, contact_points=contact_points,
                      foot_links=foot_links, root_link=urdf.root,  # type: ignore[arg-type]
                      posture=posture, mujoco=mujoco)


def package_share_dirs() -> list[Path]:
    """Folders that hold installed packages as ``<folder>/<package>/...``, first match wins.

    In order: the entries of ``BID_WBC_PACKAGE_PATH`` (``os.pathsep``-separated), then for this
    Python environment ``<site-packages>/cmeel.prefix/share`` (where pip wheels built with cmeel,
    e.g. ``example-robot-data``, install their data) and ``<sys.prefix>/share``, then
    ``<prefix>/share`` of every ``AMENT_PREFIX_PATH`` entry and every ``ROS_PACKAGE_PATH`` entry.
    Only existing folders are returned.
    """
    import site
    import sysconfig

    out: list[Path] = []
    for entry in os.environ.get("BID_WBC_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            out.append(Path(entry))
    site_dirs = [sysconfig.get_paths().get("purelib"), sysconfig.get_paths().get("platlib")]
    try:
        site_dirs += site.getsitepackages()
    except AttributeError:  # pragma: no cover - old virtualenv
        pass
    for folder in site_dirs:
        if folder:
            out.append(Path(folder) / "cmeel.prefix" / "share")
    out.append(Path(sys.prefix) / "share")
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry:
            out.append(Path(entry) / "share")
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            out.append(Path(entry))
    unique: list[Path] = []
    for folder in out:
        if folder.is_dir() and folder.resolve() not in unique:
            unique.append(folder.resolve())
    return unique


def find_package(package: str) -> Path | None:
    """The folder of the installed package ``package`` (``<share>/<package>``), or None."""
    for folder in package_share_dirs():
        if (folder / package).is_dir():
            return folder / package
    return None


def mesh_package_dirs(urdf_path: Path) -> list[Path]:
    """Folders for Pinocchio's ``package_dirs`` (``package://pkg/rest`` is ``<dir>/pkg/rest``):
    the URDF's folder and its parents, then :func:`package_share_dirs`."""
    urdf_dir = Path(urdf_path).resolve().parent
    return [urdf_dir, *urdf_dir.parents, *package_share_dirs()]


def _urdf_file(value: object, toml_path: Path, source: str) -> tuple[str, Path]:
    """``urdf`` of robot.toml: a path relative to robot.toml, or ``{ package, path }``."""
    if isinstance(value, dict):
        check_keys(value, {"package", "path"}, "urdf", source)
        package, rel = value.get("package"), value.get("path")
        if not isinstance(package, str) or not package or "/" in package:
            raise ConfigError("urdf.package", package, "the name of an installed package (e.g. "
                              "\"example-robot-data\": pip install example-robot-data)", source)
        if not isinstance(rel, str) or not rel or Path(rel).is_absolute():
            raise ConfigError("urdf.path", rel, "the URDF's path relative to the package folder",
                              source)
        folder = find_package(package)
        if folder is None:
            searched = ", ".join(map(str, package_share_dirs())) or "none"
            raise ConfigError("urdf.package", package, "package not installed (not found as "
                              f"<share>/{package} in: {searched}); for example-robot-data: "
                              "pip install 'bid-wbc[robots]'", source)
        urdf_path = (folder / rel).resolve()
        if not urdf_path.is_file():
            raise ConfigError("urdf.path", rel, f"no such file in package {package!r} "
                              f"({urdf_path})", source)
        return f"package://{package}/{rel}", urdf_path
    if not isinstance(value, str) or not value:
        raise ConfigError("urdf", value, "required: path of the URDF file, relative to robot.toml, "
                          "or { package = \"...\", path = \"...\" }", source)
    urdf_path = (toml_path.parent / value).resolve()
    if not urdf_path.is_file():
        raise ConfigError("urdf", value, f"no such file ({urdf_path})", source)
    return value, urdf_path


def _add_frames(model: pin.Model, table: dict, source: str) -> None:
    """``[frames]``: fixed frames ``name = { parent, xyz, rpy }`` added to ``model`` (in order)."""
    for name, spec in table.items():
        field_name = f"frames.{name}"
        if not isinstance(spec, dict):
            raise ConfigError(field_name, spec, "a table { parent = \"link or frame\", xyz = [x, y, "
                              "z] [m], rpy = [roll, pitch, yaw] [rad] }", source)
        check_keys(spec, {"parent", "xyz", "rpy"}, field_name, source)
        if model.existFrame(name):
            raise ConfigError(field_name, spec, "a frame of that name already exists", source)
        parent = spec.get("parent")
        if not isinstance(parent, str) or not model.existFrame(parent):
            frames = ", ".join(frame.name for frame in model.frames)
            raise ConfigError(f"{field_name}.parent", parent, f"unknown frame; frames: {frames}",
                              source)
        offsets = []
        for key in ("xyz", "rpy"):
            entry = spec.get(key, [0.0, 0.0, 0.0])
            if not isinstance(entry, list) or len(entry) != 3:
                raise ConfigError(f"{field_name}.{key}", entry, "a list of 3 numbers", source)
            offsets.append(np.array([finite_float(x, f"{field_name}.{key}[{i}]", source)
                                     for i, x in enumerate(entry)]))
        parent_id = model.getFrameId(parent)
        parent_frame = model.frames[parent_id]
        placement = parent_frame.placement * pin.SE3(pin.rpy.rpyToMatrix(offsets[1]), offsets[0])
        model.addFrame(pin.Frame(name, parent_frame.parentJoint, parent_id, placement,
                                 pin.FrameType.OP_FRAME))


def _build_model(urdf_path: Path, root_joint: str, source: str) -> pin.Model:
    """Pinocchio's URDF parser; urdfdom's multi-line C++ messages on stderr are captured and the
    first line becomes part of one ConfigError."""
    with _CapturedStderr() as captured:
        try:
            if root_joint == "translation":
                return pin.buildModelFromUrdf(str(urdf_path), pin.JointModelTranslation())
            if root_joint == "free_flyer":
                return pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
            return pin.buildModelFromUrdf(str(urdf_path))
        except (ValueError, RuntimeError) as exc:
            failure = exc
    reason = (str(failure).strip().splitlines() or [type(failure).__name__])[0]
    detail = [line.strip() for line in captured.text.splitlines()
              if line.strip() and not line.strip().startswith("at line ")]
    if detail:  # urdfdom's first message, e.g. "Error: Joint [knee] ... does not specify limits"
        reason = reason.rstrip(".") + ": " + " ".join(detail[0].removeprefix("Error:").split())
    raise ConfigError("urdf", str(urdf_path), f"not a valid URDF ({reason})", source) from None


class _CapturedStderr:
    """Redirect the process's stderr (file descriptor 2, where C++ writes) into a buffer."""

    def __enter__(self) -> "_CapturedStderr":
        self.text = ""
        self._file = None
        try:
            self._saved = os.dup(2)
            self._file = tempfile.TemporaryFile(mode="w+b")
            os.dup2(self._file.fileno(), 2)
        except OSError:  # pragma: no cover - no usable stderr
            self._saved = None
        return self

    def __exit__(self, *exc: object) -> None:
        if self._saved is None:  # pragma: no cover
            return
        os.dup2(self._saved, 2)
        os.close(self._saved)
        if self._file is not None:
            self._file.seek(0)
            self.text = self._file.read().decode("utf-8", "replace")
            self._file.close()


# ============================================================================ URDF checks
@dataclass(frozen=True)
class UrdfLink:
    """What the loader needs of one URDF link.

    Attributes:
        name: link name.
        mass: mass of its ``<inertial>`` [kg]; None when it has none.
        spheres: collision spheres: ((3,) centre in the link frame [m], radius [m]).
        n_collision: number of ``<collision>`` elements (any geometry).
    """

    name: str
    mass: float | None
    spheres: tuple[tuple[np.ndarray, float], ...]
    n_collision: int


@dataclass(frozen=True)
class UrdfInfo:
    """The URDF's tree as read by :func:`inspect_urdf`.

    Attributes:
        links: link name -> :class:`UrdfLink`.
        joints: joint name -> (type, parent link, child link).
        parent_joint: child link -> the joint that carries it.
        root: the root link.
        meshes: the mesh files referenced (resolved absolute paths).
    """

    links: dict[str, UrdfLink]
    joints: dict[str, tuple[str, str, str]]
    parent_joint: dict[str, str]
    root: str
    meshes: tuple[Path, ...]


_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


def resolve_mesh(filename: str, urdf_path: Path) -> Path | None:
    """The file of a URDF mesh ``filename`` (``package://pkg/rest``, ``file://``, relative to the
    URDF or absolute); None when no such file exists.

    ``package://pkg/rest`` is looked for in the URDF's folder and its parents: a folder named
    ``pkg`` (``<folder>/rest``), a sub-folder ``pkg`` (``<folder>/pkg/rest``), or ``rest`` itself
    relative to the URDF's folder; then as ``<share>/pkg/rest`` in :func:`package_share_dirs`.
    """
    urdf_dir = Path(urdf_path).resolve().parent
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        candidates = [urdf_dir / rest]
        for folder in (urdf_dir, *urdf_dir.parents):
            if folder.name == package:
                candidates.append(folder / rest)
            candidates.append(folder / package / rest)
        for path in candidates:
            if path.is_file():
                return path.resolve()
        candidates = [folder / package / rest for folder in package_share_dirs()]
    else:
        path = Path(filename)
        candidates = [path if path.is_absolute() else urdf_dir / path]
    for candidate in candidates:
        if candidate.is_file():
            return candidate.resolve()
    return None


def _vector(element: ET.Element | None, attribute: str, what: str, urdf_name: str,
            source: str) -> np.ndarray:
    text = element.get(attribute) if element is not None else None
    if text is None:
        return np.zeros(3)
    try:
        values = np.array([float(x) for x in text.split()])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise ConfigError("urdf", urdf_name, f"{what}: {attribute}={text!r} is not 3 finite numbers",
                          source)
    return values


def inspect_urdf(urdf_path: Path, urdf_name: str | None = None, source: str | None = None) -> UrdfInfo:
    """Read the URDF's XML and report its first problem as one ConfigError (field ``urdf``).

    Checks: well-formed XML with a ``<robot>`` root; named, unique links and joints; joint types;
    parent and child links that exist; one root link and no loops; an ``<inertial>`` with a
    finite mass > 0 on every link with a moving (non-fixed) joint; no collision geometry on a
    fixed link without ``<inertial>`` (MuJoCo would give it the geometry's mass, Pinocchio none);
    mesh files that exist.
    """
    urdf_name = urdf_name or str(urdf_path)
    try:
        root = ET.parse(urdf_path).getroot()
    except ET.ParseError as exc:
        raise ConfigError("urdf", urdf_name, f"not a valid URDF (XML error: {exc})", source) from None
    if root.tag != "robot":
        raise ConfigError("urdf", urdf_name, f"not a valid URDF (root element <{root.tag}>, "
                          "expected <robot>)", source)
    links: dict[str, UrdfLink] = {}
    meshes: list[Path] = []
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise ConfigError("urdf", urdf_name, "a <link> has no name", source)
        if name in links:
            raise ConfigError("urdf", urdf_name, f"link {name!r} is defined twice", source)
        mass = None
        inertial = element.find("inertial")
        if inertial is not None:
            mass_element = inertial.find("mass")
            try:
                mass = float(mass_element.get("value")) if mass_element is not None else math.nan
            except (TypeError, ValueError):
                mass = math.nan
        spheres = []
        collisions = element.findall("collision")
        for collision in collisions:
            sphere = collision.find("geometry/sphere")
            if sphere is not None:
                centre = _vector(collision.find("origin"), "xyz", f"link {name!r} collision",
                                 urdf_name, source)
                try:
                    radius = float(sphere.get("radius", "nan"))
                except ValueError:
                    radius = math.nan
                if not (math.isfinite(radius) and radius > 0):
                    raise ConfigError("urdf", urdf_name, f"link {name!r}: collision sphere radius "
                                      f"{sphere.get('radius')!r} must be > 0", source)
                spheres.append((centre, radius))
        for geometry in (*element.findall("visual/geometry/mesh"),
                         *element.findall("collision/geometry/mesh")):
            filename = geometry.get("filename", "")
            path = resolve_mesh(filename, urdf_path)
            if path is None:
                raise ConfigError("urdf", urdf_name, f"link {name!r}: mesh file {filename!r} not "
                                  f"found (relative to {Path(urdf_path).parent})", source)
            meshes.append(path)
        if mass is not None and not (math.isfinite(mass) and mass >= 0):
            shown = mass_element.get("value") if mass_element is not None else None
            raise ConfigError("urdf", urdf_name, f"link {name!r}: <mass value={shown!r}> must be "
                              "a finite number >= 0 [kg]", source)
        links[name] = UrdfLink(name, mass, tuple(spheres), len(collisions))
    if not links:
        raise ConfigError("urdf", urdf_name, "not a valid URDF (no <link>)", source)

    joints: dict[str, tuple[str, str, str]] = {}
    parent_joint: dict[str, str] = {}
    for element in root.findall("joint"):
        name = element.get("name")
        kind = element.get("type")
        if not name:
            raise ConfigError("urdf", urdf_name, "a <joint> has no name", source)
        if name in joints:
            raise ConfigError("urdf", urdf_name, f"joint {name!r} is defined twice", source)
        if kind not in _JOINT_TYPES:
            raise ConfigError("urdf", urdf_name, f"joint {name!r}: type {kind!r} is not one of "
                              f"{', '.join(_JOINT_TYPES)}", source)
        ends = []
        for tag in ("parent", "child"):
            end = element.find(tag)
            link = end.get("link") if end is not None else None
            if link not in links:
                raise ConfigError("urdf", urdf_name, f"joint {name!r}: {tag} link {link!r} does not "
                                  f"exist; links: {', '.join(links)}", source)
            ends.append(link)
        parent, child = ends
        if child in parent_joint:
            raise ConfigError("urdf", urdf_name, f"link {child!r} is the child of two joints "
                              f"({parent_joint[child]!r}, {name!r})", source)
        joints[name] = (kind, parent, child)
        parent_joint[child] = name
    roots = [link for link in links if link not in parent_joint]
    if len(roots) != 1:
        raise ConfigError("urdf", urdf_name, f"must have exactly one root link (a link that is no "
                          f"joint's child), found {len(roots)}: {', '.join(roots) or 'none'}", source)
    for link in links:  # every link must reach the root (no loops)
        seen, current = set(), link
        while current in parent_joint:
            if current in seen:
                raise ConfigError("urdf", urdf_name, f"the joints form a loop through link "
                                  f"{link!r}", source)
            seen.add(current)
            current = joints[parent_joint[current]][1]

    for name, link in links.items():
        if name not in parent_joint:
            continue
        joint, (kind, _, _) = parent_joint[name], joints[parent_joint[name]]
        if kind != "fixed" and not (link.mass is not None and math.isfinite(link.mass)
                                    and link.mass > 0):
            what = "has no <inertial>" if link.mass is None else f"has mass {link.mass!r}"
            raise ConfigError("urdf", urdf_name, f"link {name!r} (moving joint {joint!r}) {what}: "
                              "every moving link needs an <inertial> with mass > 0", source)
        if kind == "fixed" and link.mass is None and link.n_collision:
            raise ConfigError("urdf", urdf_name, f"link {name!r} (fixed joint {joint!r}) has "
                              "collision geometry but no <inertial>: MuJoCo would give it the "
                              "geometry's mass, Pinocchio none; add an <inertial> or move the "
                              "collision to the parent link", source)
    return UrdfInfo(links, joints, parent_joint, roots[0], tuple(meshes))


# ============================================================================ contact points
def _carrier_link(model: pin.Model, urdf: UrdfInfo, frame_name: str) -> str:
    """The URDF link of the foot's rigid body that carries ``frame_name``: the nearest link with
    collision geometry on the way from the frame up its parent frames to the link moved by the
    frame's joint (a point foot on a fixed, massless link below the shank: that link), else the
    link moved by the joint."""
    joint_name = model.names[model.frames[model.getFrameId(frame_name)].parentJoint]
    entry = urdf.joints.get(joint_name)
    carrier = entry[2] if entry is not None else urdf.root
    frame_id = model.getFrameId(frame_name)
    while True:
        frame = model.frames[frame_id]
        if frame.type == pin.FrameType.BODY and frame.name in urdf.links:
            if frame.name == carrier or urdf.links[frame.name].n_collision:
                return frame.name
        if frame.parentFrame == frame_id or frame.parentJoint != model.frames[frame.parentFrame].parentJoint:
            return carrier
        frame_id = frame.parentFrame


def _contact_points(model: pin.Model, urdf: UrdfInfo, contact_model: str,
                    foot_frames: tuple[str, ...], foot_links: tuple[str, ...], contact: dict,
                    frames: tuple[str, ...], source: str
                    ) -> tuple[tuple[tuple[str, ...], ...], tuple[np.ndarray, ...]]:
    """Contact frames and points per foot; for rigid_foot, adds the frames to ``model``."""
    if contact_model == "massless_leg_point_foot":
        return ((), ()), _empty_points()
    if contact_model == "rigid_point_foot":
        return tuple((foot,) for foot in foot_frames), (np.zeros((1, 3)), np.zeros((1, 3)))
    table = take_table(contact, "points", source, required=False)
    check_keys(table, set(LEGS), "contact.points", source)
    names: list[tuple[str, ...]] = []
    points: list[np.ndarray] = []
    for leg, foot, link in zip(LEGS, foot_frames, foot_links):
        field_name = f"contact.points.{leg}"
        foot_id = model.getFrameId(foot)
        foot_frame = model.frames[foot_id]
        if leg in table:
            leg_points = _listed_points(model, table[leg], foot_frame, field_name, frames, source)
        else:
            link_placement = model.frames[model.getFrameId(link)].placement
            leg_points = np.array([foot_frame.placement.actInv(link_placement.act(centre))
                                   - radius * np.array([0.0, 0.0, 1.0])
                                   for centre, radius in urdf.links[link].spheres]).reshape(-1, 3)
            leg_points[np.abs(leg_points) < 1e-12] = 0.0  # rounding of the placements
            if not len(leg_points):
                raise ConfigError(field_name, None, f"foot link {link!r} (carrying frame {foot!r}) "
                                  "has no collision sphere: list the contact points [m] in the foot "
                                  "frame, e.g. points = { " + leg + " = [[0.1, 0.04, 0.0], ...] }",
                                  source)
        leg_names = []
        for i, point in enumerate(leg_points):
            frame_name = f"{foot}_c{i}"
            if frame_name in frames:
                raise ConfigError(field_name, frame_name, "the contact frame name already exists in "
                                  "the URDF; rename that link or joint", source)
            if not model.existFrame(frame_name):  # (both legs may name the same foot frame)
                model.addFrame(pin.Frame(frame_name, foot_frame.parentJoint, foot_id,
                                         foot_frame.placement * pin.SE3(np.eye(3), point),
                                         pin.FrameType.OP_FRAME))
            leg_names.append(frame_name)
        names.append(tuple(leg_names))
        points.append(leg_points)
    return tuple(names), tuple(points)  # type: ignore[return-value]


def _listed_points(model: pin.Model, value: object, foot_frame: pin.Frame, field_name: str,
                   frames: tuple[str, ...], source: str) -> np.ndarray:
    """``points.<leg>``: a non-empty list of [x, y, z] [m] in the foot frame or frame names
    (rigidly attached to the foot)."""
    if not isinstance(value, list) or not value:
        raise ConfigError(field_name, value, "a non-empty list of [x, y, z] points [m] in the foot "
                          "frame (or names of frames on the foot)", source)
    out = np.zeros((len(value), 3))
    for i, entry in enumerate(value):
        item = f"{field_name}[{i}]"
        if isinstance(entry, str):
            if entry not in frames:
                raise ConfigError(item, entry, f"unknown frame; frames: {', '.join(frames)}",
                                  source)
            frame = model.frames[model.getFrameId(entry)]
            if frame.parentJoint != foot_frame.parentJoint:
                raise ConfigError(item, entry, f"frame is not on the foot (joint "
                                  f"{model.names[foot_frame.parentJoint]!r})", source)
            out[i] = foot_frame.placement.actInv(frame.placement.translation)
        elif isinstance(entry, list) and len(entry) == 3:
            out[i] = [finite_float(x, f"{item}[{k}]", source) for k, x in enumerate(entry)]
        else:
            raise ConfigError(item, entry, "a point [x, y, z] [m] in the foot frame or a frame "
                              "name", source)
    return out


# ============================================================================ posture, mujoco
def _posture(model: pin.Model, actuated: tuple[str, ...], table: dict, source: str) -> np.ndarray:
    check_keys(table, {"joints"}, "posture", source)
    joints = take_table(table, "joints", source, required=False)
    return _set_angles(model, actuated, pin.neutral(model), joints.items(), "posture.joints",
                       source)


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


def _numbers(table: dict, key: str, default: tuple[float, ...], sizes: tuple[int, ...],
             source: str) -> tuple[float, ...]:
    if key not in table:
        return default
    value = table[key]
    field_name = f"mujoco.{key}"
    if not isinstance(value, list) or len(value) not in sizes:
        raise ConfigError(field_name, value, f"a list of {' or '.join(map(str, sizes))} numbers",
                          source)
    return tuple(finite_float(x, f"{field_name}[{i}]", source) for i, x in enumerate(value))


def _mujoco_settings(table: dict, source: str) -> MujocoSettings:
    defaults = MujocoSettings()
    check_keys(table, {"timestep", "friction", "solref", "solimp", "integrator", "cone",
                       "impratio"}, "mujoco", source)
    timestep = number(table, "timestep", "mujoco", source, default=defaults.timestep, minimum=0.0,
                      strict_min=True)
    friction = number(table, "friction", "mujoco", source, default=defaults.friction, minimum=0.0,
                      strict_min=True)
    solref = _numbers(table, "solref", defaults.solref, (2,), source)
    if not (all(x > 0 for x in solref) or all(x < 0 for x in solref)):
        raise ConfigError("mujoco.solref", list(solref), "[timeconst > 0, dampratio > 0] or "
                          "[-stiffness < 0, -damping < 0]", source)
    solimp = _numbers(table, "solimp", defaults.solimp, (3, 5), source)
    if not (0 < solimp[0] <= solimp[1] < 1 and solimp[2] > 0):
        raise ConfigError("mujoco.solimp", list(solimp), "[dmin, dmax, width(, midpoint, power)] "
                          "with 0 < dmin <= dmax < 1 and width > 0", source)
    integrator = table.get("integrator", defaults.integrator)
    if integrator not in INTEGRATORS:
        raise ConfigError("mujoco.integrator", integrator, f"one of {', '.join(INTEGRATORS)}",
                          source)
    cone = table.get("cone", defaults.cone)
    if cone not in CONES:
        raise ConfigError("mujoco.cone", cone, f"one of {', '.join(CONES)}", source)
    impratio = number(table, "impratio", "mujoco", source, default=defaults.impratio,
                      minimum=1.0)
    return MujocoSettings(timestep=timestep, friction=friction, solref=solref, solimp=solimp,
                          integrator=integrator, cone=cone, impratio=impratio)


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
    """Total mass and neutral CoM; raise if M(q0) is not finite or not regular (Pinocchio's
    dynamics would return NaN without an error)."""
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
                "under a rotating joint, a regular rotational inertia", source)
    if not total_mass > 0:
        raise ConfigError("urdf", urdf_name, "total mass must be > 0", source)
    com = np.array(pin.centerOfMass(model, data, q0))
    return total_mass, com
