"""``bid-wbc view``: a saved log replayed in Meshcat or written as an HTML page."""
from __future__ import annotations

import json
import time
from pathlib import Path

from .common import EXIT_OK, _fell_note

def _saved_note(log_path: Path) -> str | None:
    """The fell note of the ``summary.json`` beside a log, if there is a readable one."""
    try:
        summary = json.loads((log_path.parent / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return _fell_note(summary) if isinstance(summary, dict) else None


def cmd_view(args) -> int:
    """``bid-wbc view``: validate the log, then write HTML or serve the replay until Ctrl-C."""
    from ..validation import Outputs
    from ..viz import html_page, load_log, replay, start_server
    from ..viz.logio import check_log

    outputs = Outputs(html=args.html) if args.html is not None else None
    field = "--robot" if args.robot is not None else None
    log = load_log(Path(args.log), robot=args.robot, robot_field=field)  # archive, keys, values
    _, robot = check_log(log, args.robot, field)   # the multibody robot (None: point mass)
    mass = args.mass if args.mass is not None else (robot.mass if robot is not None else 50.0)

    if outputs is not None:
        try:
            page = html_page(log, mass, note=_saved_note(Path(args.log)), robot=robot)
            outputs.stage(args.html, lambda handle: handle.write(page.encode("utf-8")))
            outputs.commit()
        except BaseException:
            outputs.abort()
            raise
        print(f"wrote {args.html}")
        return EXIT_OK
    vis, url = start_server()
    print(f"Meshcat viewer: {url} (waiting for a browser; Ctrl-C ends)", flush=True)
    replay(log, vis, mass=mass, wait=True, robot=robot)
    print("replay done; the viewer stays up until Ctrl-C", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        return EXIT_OK
