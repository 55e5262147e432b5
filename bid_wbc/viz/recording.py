"""Log -> meshcat ``Animation`` -> one self-contained static HTML file.

The page (:mod:`bid_wbc.viz.page`) inlines meshcat's viewer bundle
(``meshcat/viewer/dist/main.min.js``, three.js included) and the scene as base64 msgpack
commands in a JSON ``<script>`` block, decoded synchronously at load time; it loads no script,
stylesheet or font from anywhere and opens offline from ``file://``.  Floats are packed in
single precision (about 2 um at 30 m).

Open ``page.html#t=2.5`` to show the animation paused at t = 2.5 s (used for screenshots).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import meshcat
import numpy as np
from meshcat.animation import Animation

from .logio import check_log, decimate, frame_indices, log_row, log_terrain
from .page import _VIEWER_JS, pack_command, render_html, viewer_js  # noqa: F401 (re-exported)
from .scene import Scene, log_bounds
from .style import DEFAULT_CAMERA, DEFAULT_LOOK_HEIGHT, Style
from .window import RecordingWindow

def compress_animation(animation: Animation) -> None:
    """Drop keys inside runs of equal values (exact for linear and step interpolation)."""
    for clip in animation.clips.values():
        for track in clip.tracks.values():
            frames, values = track.frames, track.values
            if len(frames) <= 2:
                continue
            keep = [0]
            for i in range(1, len(frames) - 1):
                if not (values[i] == values[i - 1] and values[i] == values[i + 1]):
                    keep.append(i)
            keep.append(len(frames) - 1)
            track.frames = [frames[i] for i in keep]
            track.values = [values[i] for i in keep]


def record(log: dict, mass: float, fps: float = 30.0, *, gravity: float = 9.81,
           style: Style | None = None, camera=DEFAULT_CAMERA, look_height: float = DEFAULT_LOOK_HEIGHT,
           follow: bool = True, compress: bool = True, robot=None, terrain=None,
           ) -> tuple[meshcat.Visualizer, Scene, Animation]:
    """Build the scene and its animation (one frame per 1/fps of log time) on a RecordingWindow.

    A multibody log (with ``q``) draws its URDF robot (the log's ``robot`` entry, or ``robot``:
    a name, path or RobotModel); its visual geometry (primitives and meshes) is embedded.
    ``terrain``: the run's :class:`bid_wbc.terrain.Terrain`, drawn on the ground (default: the
    log's ``terrain`` entry, if any).

    Returns (vis, scene, animation); ``vis.window`` is the :class:`RecordingWindow` and
    ``vis.static_html()`` the page.  Frame i shows tick ``frame_indices(log['t'], fps)[i]``.
    """
    _, model = check_log(log, robot)
    terrain = log_terrain(log) if terrain is None else terrain
    vis = meshcat.Visualizer(window=RecordingWindow(keep_commands=False))
    scene = Scene(vis, mass, gravity=gravity, style=style, follow=follow, camera=camera,
                  look_height=look_height, robot=model, terrain=terrain)
    scene.setup(bounds=log_bounds(log, scene.style.ground_margin),
                nominal_path=decimate(np.asarray(log["joystick_pos"]), np.asarray(log["t"]), 0.05))
    indices = frame_indices(log["t"], fps)
    scene.update(log_row(log, int(indices[0])))          # the still scene = frame 0
    animation = Animation(default_framerate=fps)
    for i, k in enumerate(indices):
        scene.update(log_row(log, int(k)), frame=animation.at_frame(vis, i))
    if compress:
        compress_animation(animation)
    vis.set_animation(animation, play=True, repetitions=1)
    return vis, scene, animation


def html_page(log: dict, mass: float, fps: float = 30.0, note: str | None = None,
              **kwargs) -> str:
    """The run as a self-contained static HTML page (see :func:`write_html`); a log without
    ticks (a run that fell at once) gives a page with only the note."""
    if "t" in log and np.ndim(log["t"]) == 1 and len(log["t"]) == 0:
        return render_html([], note=note or "the run has no ticks")
    vis, _, _ = record(log, mass, fps, **kwargs)
    return render_html(vis.window.scene_commands(), note=note)


# Sizes of a recording, measured on pages written by `bid-wbc run --html` (meshcat 0.3's viewer
# bundle, 30 frames/s): a point-mass page grew by 108 kB per simulated second (the default
# scenario, running and turning; 98 kB on the stepping stones), i.e. 108 bytes per tick at
# dt = 1 ms; biped3d (21 visual geometries) by 141 kB/s (141 B per 1 ms tick), the G1 (35
# meshes) by 163 kB/s: about 1.57 kB/s per visual geometry on top of the point-mass scene.  The
# fixed part is the viewer bundle, 115 kB of scene, about 1.2 kB per visual geometry and the
# meshes, base64-encoded (4/3 of their files: 19.3 MB for the G1's 14.5 MB of STL).  The frames
# follow simulated time, so the growth per tick scales with dt.
HTML_BYTES_PER_SECOND = 108_300.0
"""Growth of a point-mass page per simulated second [bytes]."""
HTML_BYTES_PER_SECOND_PER_VISUAL = 1_570.0
"""Growth per simulated second per visual geometry of a multibody robot [bytes]."""
HTML_SCENE_BYTES = 115_000.0
"""Fixed bytes besides the viewer bundle: the scene's objects and first frame."""
HTML_BYTES_PER_VISUAL = 1_200.0
"""Fixed bytes per visual geometry of a multibody robot (besides its mesh files)."""


def _visual_geometry(robot) -> tuple[int, int]:
    """(visual geometries, bytes of their mesh files) of a RobotModel's URDF."""
    import xml.etree.ElementTree as ET

    from ..robot import mesh_package_dirs

    urdf = Path(robot.urdf_path)
    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError):
        return 0, 0
    dirs = mesh_package_dirs(urdf)
    visuals = root.findall("./link/visual")
    mesh_bytes = 0
    for mesh in root.findall("./link/visual/geometry/mesh"):
        name = mesh.get("filename") or ""
        if name.startswith("package://"):
            candidates = [d / name[len("package://"):] for d in dirs]
        elif name.startswith("file://"):
            candidates = [Path(name[len("file://"):])]
        else:
            candidates = [urdf.parent / name]
        for candidate in candidates:
            try:
                mesh_bytes += candidate.stat().st_size
                break
            except OSError:
                continue
    return len(visuals), mesh_bytes


def estimate_html_bytes(ticks: int, dt: float, robot=None, fps: float = 30.0) -> int:
    """About how large the page of a run of ``ticks`` ticks of ``dt`` seconds will be [bytes]
    (a run that falls writes less); ``robot``: the multibody robot drawn (a RobotModel, name or
    robot.toml path), None for the point mass.  From the sizes measured above (within about
    10 % on the shipped robots and scenarios)."""
    seconds = max(0, int(ticks)) * float(dt)
    per_second, fixed = HTML_BYTES_PER_SECOND, _VIEWER_JS.stat().st_size + HTML_SCENE_BYTES
    if robot is not None:
        from ..robot import RobotModel, load_robot

        model = robot if isinstance(robot, RobotModel) else load_robot(robot)
        visuals, mesh_bytes = _visual_geometry(model)
        per_second += HTML_BYTES_PER_SECOND_PER_VISUAL * visuals
        fixed += HTML_BYTES_PER_VISUAL * visuals + mesh_bytes * 4 / 3
    return int(round(fixed + per_second * seconds * fps / 30.0))


def write_html(log: dict, path, mass: float, fps: float = 30.0, note: str | None = None,
               **kwargs) -> Path:
    """Write the run as a self-contained static HTML animation; return its path.

    ``note`` is shown over the view (the CLI passes "fell: <reason>" for a fallen run);
    ``kwargs`` go to :func:`record` (gravity, style, camera, look_height, follow, robot,
    terrain).  The
    page is written to a temporary file beside ``path`` and renamed: never half a page.
    """
    page = html_page(log, mass, fps, note, **kwargs)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            out.write(page)
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise
    return path

