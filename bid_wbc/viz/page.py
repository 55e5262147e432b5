"""The static HTML page: lowered meshcat commands -> one self-contained HTML file.

:func:`render_html` inlines meshcat's viewer bundle (``meshcat/viewer/dist/main.min.js``,
three.js included, :func:`viewer_js`) and the commands as base64 msgpack (:func:`pack_command`,
floats in single precision) in a JSON ``<script>`` block, decoded synchronously at load time.
The page loads nothing from anywhere and opens offline from ``file://``; ``page.html#t=2.5``
shows the animation paused at t = 2.5 s.  :mod:`bid_wbc.viz.recording` builds the commands of a
run, :class:`~bid_wbc.viz.window.RecordingWindow` renders its scene with it.
"""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import meshcat
import umsgpack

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
