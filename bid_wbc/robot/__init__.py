"""Load a robot (``robots/<name>/robot.toml`` + URDF) into Pinocchio.

One loader for every robot: the paper's point mass (URDF with a translation-only root) and
free-flyer URDF bipeds.  The keys of ``robot.toml`` (``urdf``, ``root_joint``, ``[frames]``,
``[contact]``, ``[limits]``, ``[posture]``, ``[mujoco]``, ``[drake]``), each with its unit,
default and meaning: docs/configuration.md.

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

Modules: :mod:`~bid_wbc.robot.model` (:class:`RobotModel`), :mod:`~bid_wbc.robot.loading`
(:func:`load_robot`), :mod:`~bid_wbc.robot.packages` (package and mesh folder search),
:mod:`~bid_wbc.robot.urdf` (URDF checks), :mod:`~bid_wbc.robot.contacts` (contact points),
:mod:`~bid_wbc.robot.mujoco_settings` (``[mujoco]``), :mod:`~bid_wbc.robot.drake_settings`
(``[drake]``).
"""
from .loading import load_robot
from .model import CONTACT_MODELS, LEGS, ROOT_JOINTS, RobotModel
from .drake_settings import APPROXIMATIONS, DrakeSettings
from .mujoco_settings import CONES, INTEGRATORS, MujocoSettings
from .packages import find_package, mesh_package_dirs, package_share_dirs
from .urdf import UrdfInfo, UrdfLink, absolute_meshes, inspect_urdf, resolve_mesh

__all__ = [
    "APPROXIMATIONS", "CONES", "CONTACT_MODELS", "DrakeSettings", "INTEGRATORS", "LEGS", "MujocoSettings", "ROOT_JOINTS",
    "RobotModel", "UrdfInfo", "UrdfLink", "find_package", "inspect_urdf", "load_robot",
    "absolute_meshes", "mesh_package_dirs", "package_share_dirs", "resolve_mesh",
]
