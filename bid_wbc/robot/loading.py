"""``robot.toml`` -> :class:`~bid_wbc.robot.model.RobotModel`: :func:`load_robot`.

Reads and checks every table of ``robot.toml`` (the format is in :mod:`bid_wbc.robot`): the URDF
file (a path, or ``{ package, path }`` found by :mod:`bid_wbc.robot.packages`), checked by
:mod:`bid_wbc.robot.urdf` and built by Pinocchio (urdfdom's messages captured), the extra
``[frames]``, the contact description (:mod:`bid_wbc.robot.contacts`), torque limits, posture,
``[mujoco]`` (:mod:`bid_wbc.robot.mujoco_settings`), ``[drake]``
(:mod:`bid_wbc.robot.drake_settings`), and that the mass matrix is finite and
regular at the neutral configuration.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from ..resources import resolve
from ..tomlio import check_keys, finite_float, number, read_toml, take_table
from .contacts import _carrier_link, _contact_points
from .model import _ROOT_NV, CONTACT_MODELS, LEGS, ROOT_JOINTS, RobotModel, _set_angles
from .drake_settings import _drake_settings
from .mujoco_settings import _mujoco_settings
from .packages import find_package, package_share_dirs
from .urdf import inspect_urdf

_UNBOUNDED = 1e300  # Pinocchio's "no effort limit" is 1.8e308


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
                      "posture", "mujoco", "drake"}, "robot", source)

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
    drake = _drake_settings(take_table(data, "drake", source, required=False), source,
                            mujoco.friction)

    mass, com_neutral = _check_mass_matrix(model, urdf_name, source)
    return RobotModel(name=name, model=model, urdf_path=urdf_path, root_joint=root_joint,
                      contact_model=contact_model, foot_frames=foot_frames,  # type: ignore[arg-type]
                      leg_attachment=leg_attachment, mu=mu, max_leg_force=max_leg_force, mass=mass,
                      actuated_joints=actuated, torque_limits=torque_limits,
                      com_neutral=com_neutral, toml_path=toml_path,
                      contact_frames=contact_frames, contact_points=contact_points,
                      foot_links=foot_links, root_link=urdf.root,  # type: ignore[arg-type]
                      posture=posture, mujoco=mujoco, drake=drake)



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



def _posture(model: pin.Model, actuated: tuple[str, ...], table: dict, source: str) -> np.ndarray:
    check_keys(table, {"joints"}, "posture", source)
    joints = take_table(table, "joints", source, required=False)
    return _set_angles(model, actuated, pin.neutral(model), joints.items(), "posture.joints",
                       source)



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
