"""The contact points of the feet (``[contact]`` of ``robot.toml``).

Per contact model: none (``massless_leg_point_foot``), the foot frame's origin
(``rigid_point_foot``), or a rigid set of points per foot (``rigid_foot``: listed in
``contact.points``, by default the bottom points of the collision spheres of the link that
carries the foot frame); the loader adds one Pinocchio frame per point (``<foot frame>_c<i>``).
:func:`_carrier_link` finds the URDF link of a foot's rigid body.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from ..tomlio import check_keys, finite_float, take_table
from .model import LEGS, _empty_points
from .urdf import UrdfInfo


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
