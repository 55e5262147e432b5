"""Screenshots of an HTML recording with headless Chromium (Debian's ``chromium`` package).

WebGL runs on SwiftShader (``--enable-unsafe-swiftshader``; ``--use-gl=swiftshader`` renders a
blank page with Chromium 120+).  A fresh profile directory and no background networking keep the
browser from contacting anything.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import BidError

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


class BrowserError(BidError, RuntimeError):
    """No Chromium found, or it failed to write the screenshot."""


def find_chromium() -> str | None:
    """Path of a Chromium binary ($CHROMIUM, else the first of CHROMIUM_NAMES on PATH), or None."""
    explicit = os.environ.get("CHROMIUM")
    if explicit:
        return explicit if Path(explicit).is_file() else shutil.which(explicit)
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(page, png_path, *, time: float | None = None, size=(1024, 768),
               budget_ms: int = 5000, chromium: str | None = None, timeout: float = 60.0) -> Path:
    """Render ``page`` headless and write a PNG of ``size`` (width, height) pixels.

    page:
        An HTML file (e.g. from :func:`~bid_wbc.viz.recording.write_html`) or an
        ``http://127.0.0.1:...`` URL (a live viewer from :func:`~bid_wbc.viz.server.start_server`).
    time:
        Show a recording paused at this time [s] (``#t=`` of :mod:`bid_wbc.viz.recording`).
    budget_ms:
        Virtual time the page gets before the shot (loading + first frames).
    """
    chromium = chromium or find_chromium()
    if chromium is None:
        raise BrowserError("no Chromium found: install it (apt-get install -y chromium) or set $CHROMIUM")
    if isinstance(page, str) and page.startswith(("http://127.0.0.1", "http://localhost")):
        url = page
    else:
        html_path = Path(page).resolve()
        if not html_path.is_file():
            raise BrowserError(f"page = {str(html_path)!r}: no such file (or a loopback http:// URL)")
        url = html_path.as_uri()
    if time is not None:
        url += f"#t={float(time):.6f}"
    png_path = Path(png_path).resolve()
    png_path.parent.mkdir(parents=True, exist_ok=True)
    if png_path.exists():
        png_path.unlink()
    with tempfile.TemporaryDirectory(prefix="bid-wbc-chromium-") as profile:
        args = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                "--no-first-run", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--disable-extensions", "--disable-default-apps",
                "--hide-scrollbars", "--mute-audio", f"--user-data-dir={profile}",
                "--enable-unsafe-swiftshader", f"--virtual-time-budget={int(budget_ms)}",
                f"--window-size={int(size[0])},{int(size[1])}", f"--screenshot={png_path}", url]
        try:
            result = subprocess.run(args, capture_output=True, text=True, timeout=timeout,
                                    stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired as error:
            raise BrowserError(f"{chromium} took more than {timeout} s for {url}") from error
    if not png_path.is_file():
        tail = " | ".join(result.stderr.strip().splitlines()[-5:])
        raise BrowserError(f"{chromium} exited with {result.returncode} and wrote no screenshot: {tail}")
    return png_path
