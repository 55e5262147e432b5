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

Modules: :mod:`~bid_wbc.robot.model` (:class:`RobotModel`), :mod:`~bid_wbc.robot.loading`
(:func:`load_robot`), :mod:`~bid_wbc.robot.packages` (package and mesh folder search),
:mod:`~bid_wbc.robot.urdf` (URDF checks), :mod:`~bid_wbc.robot.contacts` (contact points),
:mod:`~bid_wbc.robot.mujoco_settings` (``[mujoco]``).
"""
from .loading import load_robot
from .model import CONTACT_MODELS, LEGS, ROOT_JOINTS, RobotModel
from .mujoco_settings import CONES, INTEGRATORS, MujocoSettings
from .packages import find_package, mesh_package_dirs, package_share_dirs
from .urdf import UrdfInfo, UrdfLink, inspect_urdf, resolve_mesh

__all__ = [
    "CONES", "CONTACT_MODELS", "INTEGRATORS", "LEGS", "MujocoSettings", "ROOT_JOINTS",
    "RobotModel", "UrdfInfo", "UrdfLink", "find_package", "inspect_urdf", "load_robot",
    "mesh_package_dirs", "package_share_dirs", "resolve_mesh",
]
