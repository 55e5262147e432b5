"""Log -> meshcat ``Animation`` -> one self-contained static HTML file.

The page inlines meshcat's viewer bundle (``meshcat/viewer/dist/main.min.js``, three.js
included) and the scene as base64 msgpack commands in a JSON ``<script>`` block, decoded
synchronously at load time; it loads no script, stylesheet or font from anywhere and opens
offline from ``file://``.  Floats are packed in single precision (about 2 um at 30 m).

Open ``page.html#t=2.5`` to show the animation paused at t = 2.5 s (used for screenshots).
"""
from __future__ import annotations

import base64
import html
import json
import os
import tempfile
from pathlib import Path

import meshcat
import numpy as np
import umsgpack
from meshcat.animation import Animation

from .logio import check_log, decimate, frame_indices, log_row, log_terrain
from .scene import Scene, log_bounds
from .style import DEFAULT_CAMERA, DEFAULT_LOOK_HEIGHT, Style
from .window import RecordingWindow

_VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"

_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; background: #191970; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#bid-note {{ position: fixed; top: 8px; left: 8px; padding: 4px 8px; font: 14px sans-serif;
            color: #fff; background: #b22222; border-radius: 4px; z-index: 10; }}
</style>
</head>
<body>
{note}<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script type="application/json" id="bid-commands">
{commands}
</script>
<script>
(function () {{
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  window.viewer = viewer;
  var commands = JSON.parse(document.getElementById("bid-commands").textContent);
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) bytes[j] = text.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
  var match = /[#&]t=([0-9.eE+-]+)/.exec(window.location.hash);
  if (match && viewer.animator.actions.length > 0) {{
    viewer.animator.pause();
    viewer.animator.seek(parseFloat(match[1]));
  }}
}})();
</script>
</body>
</html>
"""


def viewer_js() -> str:
    """meshcat's viewer bundle, without a source-map reference (nothing else refers outside)."""
    text = _VIEWER_JS.read_text(encoding="utf-8")
    lines = [line for line in text.splitlines() if not line.startswith("//# sourceMappingURL=")]
    return "\n".join(lines)


def pack_command(command: dict) -> str:
    """A lowered meshcat command as base64 msgpack (floats in single precision)."""
    return base64.b64encode(umsgpack.packb(command, force_float_precision="single")).decode("ascii")


def render_html(commands: list[dict], title: str = "bid-wbc", note: str | None = None) -> str:
    """Self-contained HTML page that replays the lowered meshcat ``commands``; ``note`` (e.g.
    "fell at t = 2.3 s: ...") is shown in a red box over the view and in the title."""
    packed = json.dumps([pack_command(c) for c in commands], separators=(",\n", ":"))
    banner = f'<div id="bid-note">{html.escape(note)}</div>\n' if note else ""
    if note:
        title = f"{title}: {note}"
    return _TEMPLATE.format(title=html.escape(title), viewer_js=viewer_js(), commands=packed,
                            note=banner)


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

