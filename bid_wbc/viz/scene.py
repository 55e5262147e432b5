"""The running scene: ground, CoM body, feet, legs, leg force, foot targets, plans, joystick.

:class:`Scene` owns a subtree (``/meshcat/bid`` by default) of a ``meshcat.Visualizer``.
``setup`` sends the geometry once; ``update(row)`` places everything from one log row (a dict
of per-tick values, see :mod:`bid_wbc.viz.logio`), either live (``set_transform`` /
``set_property`` on the visualizer) or into one frame of a ``meshcat.animation.Animation``
(``update(row, frame=anim.at_frame(vis, i))``).

Node layout under the root (all transforms in the world frame; three.js cylinders run along
their local y axis):

==========================  =========================================================
``ground``                  sand-coloured box (top at z = 0) and a 1 m grid
``com``                     CoM sphere; translation = ``com_pos``
``feet/left|right``         foot spheres; translation = ``foot_pos[i]``
``legs/left|right``         y axis = foot - CoM, origin at the CoM, scale (1, |foot - CoM|, 1);
                            children ``swing`` / ``stance`` (one visible: stance leg highlighted)
``force``                   origin at the CoM, y axis along ``f_leg``; hidden when f_leg = 0
``force/shaft``             scale (1, shaft length, 1)
``force/head``              translation (0, shaft length, 0), uniform scale s; cone length
                            ``s * force_head_length``.  Arrow length = |f_leg| * force_scale
                            (default 1 m per body weight m g)
``targets/next|second``     foot-target discs; translation = ``foot_targets[0|1]``
``plan/sNN``                planned CoM path (``com_plan``) as a chain of thin cylinders
``joystick/heading``        cone at (joystick_pos, 0) whose y axis = (cos yaw, sin yaw, 0)
``joystick/path``           the nominal path (joystick_pos) as a flat ribbon on the ground
``td_target``               small sphere at ``com_td_target`` (the template's planned CoM at
                            the next touch-down); hidden when the row has none / not finite
==========================  =========================================================

Multibody robots (``Scene(..., robot=...)``, rows with ``q``; see
:mod:`bid_wbc.viz.robot_layer`): the URDF's visual geometry is drawn at
``robot/visuals/<geometry>`` with transform = Pinocchio's oMg at ``q``; there are no ``feet`` and
``legs`` nodes (the URDF's legs replace them) and the CoM sphere is smaller
(``style.com_radius_multibody``).  ``force`` is then the measured ground force on the robot, the
sum of ``foot_force`` over the feet (``f_leg`` when the row has no ``foot_force``), at the CoM;
``foot_force/left|right`` are arrows like ``force`` at ``foot_pos[i]`` along ``foot_force[i]``
(same length scale, hidden when zero).

With ``follow=True`` the root is translated by -(com_x, com_y, look_height) so the view (whose
orbit controls always look at the origin) follows the robot; every node's own transform stays
in world coordinates.
"""
from __future__ import annotations

import meshcat.geometry as mg
import numpy as np
from meshcat.animation import AnimationFrameVisualizer

from ..errors import ConfigError
from .camera import set_camera_position
from .logio import LogFormatError
from .nodes import NodeState
from .style import DEFAULT_CAMERA, DEFAULT_LOOK_HEIGHT, Style
from .transforms import homogeneous, rotation_y_to, rotation_z, segment_pose, translation

LEG_NAMES = ("left", "right")
TARGET_NAMES = ("next", "second")
_MIN_SCALE = 1e-6   # three.js cannot decompose a matrix with a zero scale


def _phong(color: int, **kwargs) -> mg.MeshPhongMaterial:
    return mg.MeshPhongMaterial(color=color, **kwargs)


MAX_GRID_LINES = 400
"""Most grid lines along each axis of the ground (the spacing grows on a larger ground)."""


def _ribbon(points_xy: np.ndarray, width: float, z: float) -> mg.TriangularMeshGeometry | None:
    """A flat strip of the given width [m] along a polyline in the xy plane (normals up)."""
    points = np.asarray(points_xy, dtype=float)
    points = points[np.all(np.isfinite(points), axis=1)]
    if len(points) >= 2:
        keep = np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-6]
        points = points[keep]
    if len(points) < 2:
        return None
    tangent = np.gradient(points, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1) * (width / 2.0)
    left, right = points + normal, points - normal
    n = len(points)
    vertices = np.zeros((2 * n, 3))
    vertices[0::2, :2], vertices[1::2, :2] = right, left
    vertices[:, 2] = z
    i = np.arange(n - 1)
    r0, l0, r1, l1 = 2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3
    faces = np.concatenate([np.stack([r0, r1, l1], 1), np.stack([r0, l1, l0], 1)])
    return mg.TriangularMeshGeometry(vertices, faces)


class Scene:
    """Meshcat scene of the running robot, updated from log rows.

    Parameters
    ----------
    vis:
        A ``meshcat.Visualizer`` (live server, or one on a
        :class:`~bid_wbc.viz.window.RecordingWindow`).
    mass:
        Robot mass m [kg]; the force arrow is 1 m per body weight m g by default.
    gravity:
        g [m/s^2].
    force_scale:
        Arrow length per newton [m/N]; default 1 / (m g).
    follow:
        Translate the scene so the view follows the CoM (see module docstring).
    camera:
        Camera position relative to the followed point, world axes [m]; None keeps meshcat's.
    robot:
        A multibody robot (RobotModel, or a name / ``robot.toml`` path for
        ``bid_wbc.robot.load_robot``) drawn from its URDF at each row's ``q``; None (default)
        draws the paper's point mass with its massless legs.
    terrain:
        A :class:`bid_wbc.terrain.Terrain` drawn on the ground (steps as boxes across the path,
        stones as cylinders down to their void, boxes); None or flat: the ground only.
    """

    def __init__(self, vis, mass: float, *, gravity: float = 9.81, style: Style | None = None,
                 root: str = "bid", follow: bool = True, look_height: float = DEFAULT_LOOK_HEIGHT,
                 camera=DEFAULT_CAMERA, force_scale: float | None = None, robot=None,
                 terrain=None):
        if not (np.isfinite(mass) and mass > 0):
            raise ConfigError("mass", mass, "a positive robot mass [kg]")
        if not (np.isfinite(gravity) and gravity > 0):
            raise ConfigError("gravity", gravity, "a positive gravitational acceleration [m/s^2]")
        if not root or "/" in root:
            raise ConfigError("root", root, "a non-empty node name without '/'")
        self.vis = vis
        self.root_name = root
        self.root = vis[root]
        self.mass = float(mass)
        self.gravity = float(gravity)
        self.force_scale = float(force_scale) if force_scale is not None else 1.0 / (self.mass * self.gravity)
        self.style = style or Style()
        self.follow = bool(follow)
        self.look_height = float(look_height)
        self.camera = None if camera is None else tuple(float(c) for c in camera)
        self.is_set_up = False
        self._sent: dict[str, tuple] = {}
        self._plan_segments = max(int(self.style.plan_points) - 1, 1)
        self.robot_layer = None
        self.terrain = terrain
        if robot is not None:
            from .robot_layer import RobotLayer   # pinocchio only for URDF robots
            self.robot_layer = RobotLayer(robot)

    @property
    def multibody(self) -> bool:
        """True when a URDF robot replaces the point mass's legs."""
        return self.robot_layer is not None

    # ------------------------------------------------------------------ paths
    def node(self, key: str, base=None):
        """Visualizer (or animation-frame view) of the node ``key`` under the root."""
        base = self.root if base is None else base
        return base if key == "" else base[key]

    def path(self, key: str) -> str:
        """Absolute meshcat path of node ``key`` (e.g. ``'/meshcat/bid/com'``)."""
        return self.node(key).path.lower()

    @property
    def plan_keys(self) -> list[str]:
        return [f"plan/s{i:02d}" for i in range(self._plan_segments)]

    # ------------------------------------------------------------------ setup
    def setup(self, bounds=None, nominal_path=None) -> None:
        """Send the static geometry.

        bounds:
            (x_min, x_max, y_min, y_max) of the ground [m]; default +-60 m around the origin.
        nominal_path:
            (M, 2) xy points of the joystick's nominal path drawn as a ribbon (optional).
        """
        s = self.style
        vis, node = self.vis, self.node
        vis["/Grid"].set_property("visible", False)   # meshcat's 20 m grid does not follow
        vis["/Axes"].set_property("visible", False)
        if self.camera is not None:
            set_camera_position(vis, self.camera)

        self._setup_ground(bounds)
        self._setup_terrain()
        com_radius = s.com_radius_multibody if self.multibody else s.com_radius
        node("com").set_object(mg.Sphere(com_radius), _phong(s.com, shininess=60))
        if self.multibody:
            self.robot_layer.setup(self.root)
            for leg in LEG_NAMES:
                self._setup_arrow(f"foot_force/{leg}", s.foot_force)
        else:
            for leg in LEG_NAMES:
                node(f"feet/{leg}").set_object(mg.Sphere(s.foot_radius), _phong(s.foot))
                for part, color in (("swing", s.leg), ("stance", s.leg_stance)):
                    child = node(f"legs/{leg}/{part}")
                    child.set_object(mg.Cylinder(1.0, s.leg_radius), _phong(color))
                    child.set_transform(translation([0.0, 0.5, 0.0]))
        self._setup_arrow("force", s.force)
        node("td_target").set_object(mg.Sphere(s.td_target_radius), _phong(s.td_target, opacity=0.9))
        disc_pose = homogeneous(rotation_y_to([0.0, 0.0, 1.0]), [0.0, 0.0, s.target_thickness / 2 + 0.003])
        for name, color in zip(TARGET_NAMES, (s.target_next, s.target_second)):
            disc = node(f"targets/{name}/disc")
            disc.set_object(mg.Cylinder(s.target_thickness, s.target_radius), _phong(color, opacity=0.9))
            disc.set_transform(disc_pose)
        for key in self.plan_keys:
            node(f"{key}/body").set_object(mg.Cylinder(1.0, s.plan_radius), _phong(s.plan))
            node(f"{key}/body").set_transform(translation([0.0, 0.5, 0.0]))
        cone = mg.Cylinder(s.heading_length, radiusTop=0.0, radiusBottom=s.heading_radius)
        node("joystick/heading/cone").set_object(cone, _phong(s.joystick_heading))
        node("joystick/heading/cone").set_transform(translation([0.0, s.heading_length / 2, 0.0]))
        if nominal_path is not None:
            self.set_nominal_path(nominal_path)
        self._sent.clear()
        self.is_set_up = True

    def _setup_arrow(self, key: str, color: int) -> None:
        """Arrow ``key``: ``key/shaft/body`` unit y-cylinder, ``key/head/cone`` (see module doc)."""
        s = self.style
        self.node(f"{key}/shaft/body").set_object(mg.Cylinder(1.0, s.force_shaft_radius), _phong(color))
        self.node(f"{key}/shaft/body").set_transform(translation([0.0, 0.5, 0.0]))
        head = mg.Cylinder(s.force_head_length, radiusTop=0.0, radiusBottom=s.force_head_radius)
        self.node(f"{key}/head/cone").set_object(head, _phong(color))
        self.node(f"{key}/head/cone").set_transform(translation([0.0, s.force_head_length / 2, 0.0]))

    def _arrow_states(self, key: str, origin, force) -> dict[str, NodeState]:
        """States of arrow ``key`` from ``origin`` [m] along ``force`` [N], length
        |force| * force_scale [m]; hidden when zero or not finite."""
        s = self.style
        force = np.asarray(force, dtype=float)
        magnitude = float(np.linalg.norm(force)) if np.all(np.isfinite(force)) else 0.0
        length = magnitude * self.force_scale
        shown = length > 1e-6
        head_scale = min(1.0, length / (2.0 * s.force_head_length)) if shown else 1.0
        shaft = length - head_scale * s.force_head_length if shown else 1.0
        origin = np.asarray(origin, dtype=float)
        origin = origin if np.all(np.isfinite(origin)) else np.zeros(3)
        return {key: NodeState(homogeneous(rotation_y_to(force) if shown else None, origin), visible=shown),
                f"{key}/shaft": NodeState(scale=(1.0, max(shaft, _MIN_SCALE), 1.0)),
                f"{key}/head": NodeState(translation([0.0, shaft, 0.0]), (head_scale,) * 3)}

    def _setup_ground(self, bounds) -> None:
        s = self.style
        if bounds is None:
            h = s.live_ground_half_extent
            bounds = (-h, h, -h, h)
        x0, x1, y0, y1 = (float(b) for b in bounds)
        # at most about MAX_GRID_LINES lines per axis: a coarser grid on a huge ground
        step = max(s.grid_spacing, max(x1 - x0, y1 - y0) / MAX_GRID_LINES)
        x0, y0 = np.floor(x0 / step) * step, np.floor(y0 / step) * step
        x1, y1 = np.ceil(x1 / step) * step, np.ceil(y1 / step) * step
        thickness = 0.02
        ground = self.node("ground")
        ground.set_object(mg.Box([x1 - x0, y1 - y0, thickness]), mg.MeshBasicMaterial(color=s.ground))
        # a terrain's floor (the void between stepping stones) is the ground's top
        top = 0.0 if self.terrain is None or self.terrain.is_flat else float(self.terrain.floor)
        ground.set_transform(translation([(x0 + x1) / 2, (y0 + y1) / 2, top - thickness / 2]))
        xs = np.arange(x0, x1 + step / 2, step)
        ys = np.arange(y0, y1 + step / 2, step)
        # Short pieces (two cells): some WebGL implementations (SwiftShader) drop a whole line
        # that crosses the camera plane, which long grid lines near the camera always do.
        z = thickness / 2 + 0.001   # just above the box top, in the box's frame
        bx = np.unique(np.r_[xs[::2], x1])   # piece ends along x and y
        by = np.unique(np.r_[ys[::2], y1])
        pieces = [([a, y, z], [b, y, z]) for a, b in zip(bx[:-1], bx[1:]) for y in ys]
        pieces += [([x, a, z], [x, b, z]) for a, b in zip(by[:-1], by[1:]) for x in xs]
        points = np.array(pieces, dtype=float).reshape(-1, 3)
        points[:, :2] -= [(x0 + x1) / 2, (y0 + y1) / 2]
        points = points.astype(np.float32).T
        self.node("ground/grid").set_object(
            mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=s.ground_grid)))

    def _setup_terrain(self) -> None:
        """The terrain's solids, ``terrain/<i>`` (see the class docstring)."""
        terrain = self.terrain
        if terrain is None or terrain.is_flat:
            return
        s = self.style
        material = _phong(s.terrain)
        solids = []  # (geometry, centre) of each solid
        for x0, x1, h in terrain.steps:
            bottom = min(terrain.floor, h) - 0.02
            solids.append((mg.Box([x1 - x0, s.terrain_width, h - bottom]),
                           [(x0 + x1) / 2, 0.0, (h + bottom) / 2]))
        for patch in terrain.patches:
            bottom = min(terrain.floor, patch.height) - 0.02
            depth = patch.height - bottom
            centre = [patch.centre[0], patch.centre[1], (patch.height + bottom) / 2]
            if patch.radius is not None:
                solids.append((mg.Cylinder(depth, patch.radius), centre))
            else:
                solids.append((mg.Box([2 * patch.half[0], 2 * patch.half[1], depth]), centre))
        upright = rotation_y_to([0.0, 0.0, 1.0])
        for i, (geometry, centre) in enumerate(solids):
            node = self.node(f"terrain/{i:04d}")
            node.set_object(geometry, material)
            cylinder = isinstance(geometry, mg.Cylinder)
            node.set_transform(homogeneous(upright if cylinder else None, centre))

    def set_nominal_path(self, points_xy) -> None:
        """(Re)draw the joystick's nominal path as a ribbon on the ground."""
        ribbon = _ribbon(points_xy, self.style.path_width, 0.002)
        if ribbon is not None:
            material = mg.MeshBasicMaterial(color=self.style.joystick_path)
            self.node("joystick/path").set_object(ribbon, material)

    # ------------------------------------------------------------------ state
    def frame_state(self, row: dict) -> dict[str, NodeState]:
        """Node key -> :class:`NodeState` for one log row (pure: sends nothing)."""
        try:
            com = np.asarray(row["com_pos"], dtype=float)
            feet = np.asarray(row["foot_pos"], dtype=float)
            stance_leg = int(row["stance_leg"])
            f_leg = np.asarray(row["f_leg"], dtype=float)
            targets = np.asarray(row["foot_targets"], dtype=float)
            joystick_pos = np.asarray(row["joystick_pos"], dtype=float)
            joystick_yaw = float(row["joystick_yaw"])
        except KeyError as error:
            raise LogFormatError("row keys", sorted(row), f"missing {error.args[0]!r}") from None
        s = self.style
        states: dict[str, NodeState] = {}
        if self.follow:
            states[""] = NodeState(translation([-com[0], -com[1], -self.look_height]))
        states["com"] = NodeState(translation(com))
        if self.multibody:
            if "q" not in row:
                raise LogFormatError("row keys", sorted(row), "missing 'q' (the robot's configuration)")
            states.update(self.robot_layer.states(row["q"]))
            foot_force = row.get("foot_force")
            foot_force = (np.zeros((2, 3)) if foot_force is None
                          else np.asarray(foot_force, dtype=float).reshape(2, 3))
            for i, leg in enumerate(LEG_NAMES):
                states.update(self._arrow_states(f"foot_force/{leg}", feet[i], foot_force[i]))
            if "foot_force" in row:
                f_leg = foot_force.sum(axis=0)
        else:
            for i, leg in enumerate(LEG_NAMES):
                states[f"feet/{leg}"] = NodeState(translation(feet[i]))
                pose, length = segment_pose(com, feet[i])
                states[f"legs/{leg}"] = NodeState(pose, (1.0, max(length, _MIN_SCALE), 1.0))
                states[f"legs/{leg}/swing"] = NodeState(visible=stance_leg != i)
                states[f"legs/{leg}/stance"] = NodeState(visible=stance_leg == i)
        states.update(self._arrow_states("force", com, f_leg))

        td = row.get("com_td_target")
        td = np.full(3, np.nan) if td is None else np.asarray(td, dtype=float)
        td_ok = bool(np.all(np.isfinite(td)))
        states["td_target"] = NodeState(translation(td if td_ok else np.zeros(3)), visible=td_ok)

        for i, name in enumerate(TARGET_NAMES):
            ok = bool(np.all(np.isfinite(targets[i])))
            states[f"targets/{name}"] = NodeState(translation(targets[i] if ok else np.zeros(3)), visible=ok)

        plan = row.get("com_plan")
        points = self.plan_points(plan) if plan is not None else np.zeros((0, 3))
        states["plan"] = NodeState(visible=len(points) >= 2)
        for j, key in enumerate(self.plan_keys):
            if j + 1 < len(points) and np.all(np.isfinite(points[j:j + 2])):
                pose, seg_length = segment_pose(points[j], points[j + 1])
                states[key] = NodeState(pose, (1.0, max(seg_length, _MIN_SCALE), 1.0), visible=seg_length > 1e-9)
            else:
                states[key] = NodeState(visible=False)

        heading = homogeneous(rotation_z(joystick_yaw) @ rotation_y_to([1.0, 0.0, 0.0]),
                              [joystick_pos[0], joystick_pos[1], s.heading_radius * 0.5])
        states["joystick/heading"] = NodeState(heading)
        return states

    def plan_points(self, com_plan) -> np.ndarray:
        """The points of ``com_plan`` that are drawn: finite, without repeats, at most
        ``style.plan_points`` of them (evenly subsampled, first and last kept)."""
        plan = np.asarray(com_plan, dtype=float).reshape(-1, 3)
        plan = plan[np.all(np.isfinite(plan), axis=1)]
        if len(plan) >= 2:   # phases share their end points: drop repeated points
            plan = plan[np.r_[True, np.linalg.norm(np.diff(plan, axis=0), axis=1) > 1e-9]]
        if len(plan) <= self._plan_segments + 1:
            return plan
        idx = np.unique(np.round(np.linspace(0, len(plan) - 1, self._plan_segments + 1)).astype(int))
        return plan[idx]

    # ------------------------------------------------------------------ output
    def update(self, row: dict, frame: AnimationFrameVisualizer | None = None) -> None:
        """Place the scene at one log row: live, or into ``frame = anim.at_frame(vis, i)``."""
        if not self.is_set_up:
            self.setup()
        states = self.frame_state(row)
        if frame is None:
            self._apply_live(states)
        else:
            if not isinstance(frame, AnimationFrameVisualizer):
                raise ConfigError("frame", type(frame).__name__, "an Animation.at_frame(vis, i) view")
            self._apply_frame(states, frame[self.root_name])

    def _apply_live(self, states: dict[str, NodeState]) -> None:
        for key, state in states.items():
            if state.transform is not None or state.scale is not None:
                matrix = np.eye(4) if state.transform is None else state.transform
                if state.scale is not None:
                    matrix = matrix @ np.diag([*state.scale, 1.0])
                signature = ("T", matrix.round(9).tobytes())
                if self._sent.get(key + "#T") != signature:
                    self.node(key).set_transform(matrix)
                    self._sent[key + "#T"] = signature
            if state.visible is not None and self._sent.get(key + "#V") != state.visible:
                self.node(key).set_property("visible", bool(state.visible))
                self._sent[key + "#V"] = state.visible

    def _apply_frame(self, states: dict[str, NodeState], base) -> None:
        for key, state in states.items():
            target = self.node(key, base)
            if state.transform is not None:
                target.set_transform(state.transform)
            if state.scale is not None:
                target.set_property("scale", "vector3", [float(v) for v in state.scale])
            if state.visible is not None:
                target.set_property("visible", "boolean", bool(state.visible))


def log_bounds(log: dict, margin: float) -> tuple[float, float, float, float]:
    """xy extent (x_min, x_max, y_min, y_max) of CoM, feet and targets in a log, plus margin [m]."""
    xy = [np.asarray(log["com_pos"])[:, :2], np.asarray(log["foot_pos"])[..., :2].reshape(-1, 2),
          np.asarray(log["foot_targets"])[..., :2].reshape(-1, 2)]
    xy = np.concatenate(xy)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if len(xy) == 0:
        return (-margin, margin, -margin, margin)
    lo, hi = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
