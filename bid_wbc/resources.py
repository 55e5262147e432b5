"""Locate the shipped data folders (``robots/``, ``controllers/``, ``examples/scenarios/``).

They are found from a source checkout (beside the ``bid_wbc`` package) and from an installed
wheel (installed as data files under ``<prefix>/share/bid-wbc``).  ``BID_WBC_DATA`` overrides both.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

_KINDS = ("robots", "controllers", "scenarios")


def _candidates() -> list[Path]:
    roots: list[Path] = []
    env = os.environ.get("BID_WBC_DATA")
    if env:
        roots.append(Path(env))
    roots.append(Path(__file__).resolve().parent.parent)  # source checkout
    roots.append(Path(sys.prefix) / "share" / "bid-wbc")  # installed wheel
    return roots


def data_dir(kind: str) -> Path:
    """Folder holding the shipped data of ``kind`` (one of robots, controllers, scenarios)."""
    if kind not in _KINDS:
        raise ValueError(f"kind = {kind!r}: one of {', '.join(_KINDS)}")
    sub = Path("examples") / "scenarios" if kind == "scenarios" else Path(kind)
    for root in _candidates():
        path = root / sub
        if path.is_dir():
            return path
    raise FileNotFoundError(f"no {kind} folder found under {', '.join(map(str, _candidates()))}")


def resolve(kind: str, name_or_path: str | os.PathLike, suffix: str = ".toml") -> Path:
    """Return the file for a shipped name (``paper``) or an explicit path (``./my.toml``).

    Raises :class:`bid_wbc.errors.ConfigError` naming the known names when neither exists.
    """
    from .errors import ConfigError

    text = str(name_or_path)
    path = Path(text)
    if path.suffix == suffix or os.sep in text or path.exists():
        if path.is_file():
            return path
        if path.is_dir() and (path / f"robot{suffix}").is_file():
            return path / f"robot{suffix}"
        raise ConfigError(kind.rstrip("s"), text, "no such file")
    folder = data_dir(kind)
    if kind == "robots":
        candidate = folder / text / f"robot{suffix}"
        known = sorted(p.parent.name for p in folder.glob(f"*/robot{suffix}"))
    else:
        candidate = folder / f"{text}{suffix}"
        known = sorted(p.stem for p in folder.glob(f"*{suffix}"))
    if candidate.is_file():
        return candidate
    raise ConfigError(kind.rstrip("s"), text, f"unknown name; known: {', '.join(known) or 'none'}")
