"""Locate the shipped data folders (``robots/``, ``controllers/``, ``examples/scenarios/``; the
overrides of the tuned controllers, ``controllers/overrides/``).

They are found from a source checkout (beside the ``bid_wbc`` package) and from an installed
wheel (installed as data files under ``<prefix>/share/bid-wbc``).  ``BID_WBC_DATA`` overrides both.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

_KINDS = ("robots", "controllers", "scenarios", "overrides")


def _candidates() -> list[Path]:
    roots: list[Path] = []
    env = os.environ.get("BID_WBC_DATA")
    if env:
        roots.append(Path(env))
    roots.append(Path(__file__).resolve().parent.parent)  # source checkout
    roots.append(Path(sys.prefix) / "share" / "bid-wbc")  # installed wheel
    return roots


def data_dir(kind: str) -> Path:
    """Folder holding the shipped data of ``kind`` (one of robots, controllers, scenarios,
    overrides)."""
    if kind not in _KINDS:
        raise ValueError(f"kind = {kind!r}: one of {', '.join(_KINDS)}")
    sub = {"scenarios": Path("examples") / "scenarios",
           "overrides": Path("controllers") / "overrides"}.get(kind, Path(kind))
    for root in _candidates():
        path = root / sub
        if path.is_dir():
            return path
    raise FileNotFoundError(f"no {kind} folder found under {', '.join(map(str, _candidates()))}")


def _is_path(name_or_path: str | os.PathLike, suffix: str) -> bool:
    """A path, not a name: a ``PathLike``, or text with a path separator or ending in ``suffix``."""
    if isinstance(name_or_path, os.PathLike):
        return True
    text = str(name_or_path)
    return text.endswith(suffix) or any(sep and sep in text for sep in ("/", os.sep, os.altsep))


def _shipped(kind: str, name: str, suffix: str) -> tuple[Path | None, list[str]]:
    """The shipped file of ``name`` (None when there is none) and the shipped names."""
    try:
        folder = data_dir(kind)
    except OSError:
        return None, []
    if kind == "robots":
        candidate = folder / name / f"robot{suffix}"
        known = sorted(p.parent.name for p in folder.glob(f"*/robot{suffix}"))
    else:
        candidate = folder / f"{name}{suffix}"
        known = sorted(p.stem for p in folder.glob(f"*{suffix}"))
    return (candidate if candidate.is_file() else None), known


def _same(a: Path, b: Path) -> bool:
    try:
        return a.samefile(b)
    except OSError:
        return False


def resolve(kind: str, name_or_path: str | os.PathLike, suffix: str = ".toml") -> Path:
    """Return the file for a shipped name (``paper``) or an explicit path (``./my.toml``).

    The rule (docs/contract.md, "Names and paths"):

    * a **path** is a ``PathLike`` or text that contains a path separator or ends in ``.toml``
      (``./g1``, ``robots/g1``, ``my.toml``); it names that file, or for robots that folder's
      ``robot.toml``;
    * any other text is a **name**: the shipped item of that name.  A file or folder of the same
      name in the working directory never shadows it; only for robots, a folder that holds a
      ``robot.toml`` is also a robot, so a name that is both a shipped robot and such a folder
      (not the shipped one itself) is ambiguous, and a name that is only such a folder is the
      folder.

    Raises :class:`bid_wbc.errors.ConfigError` (one line) for a path that holds no such file, an
    ambiguous robot name (saying to write ``./NAME`` for the folder or the shipped robot's path)
    and an unknown name (listing the known names).
    """
    from .errors import ConfigError

    field = kind.rstrip("s")
    text = str(name_or_path)
    if not text:
        known = ", ".join(_shipped(kind, "", suffix)[1]) or "none"
        raise ConfigError(field, text, f"a shipped name ({known}) or a path")
    if _is_path(name_or_path, suffix):
        path = Path(text)
        if path.is_file():
            return path
        if path.is_dir():
            if kind == "robots":
                if (path / f"robot{suffix}").is_file():
                    return path / f"robot{suffix}"
                raise ConfigError(field, text, f"a folder without a robot{suffix}")
            raise ConfigError(field, text, f"a folder, not a {suffix} file")
        raise ConfigError(field, text, "no such file")

    shipped, known = _shipped(kind, text, suffix)
    local = Path(text)
    local_robot = local / f"robot{suffix}"
    here = f".{os.sep}{text}"
    if kind == "robots" and local_robot.is_file():
        if shipped is None:
            return local_robot
        if _same(shipped, local_robot):  # the shipped folder itself (run from robots/)
            return shipped
        raise ConfigError(field, text, f"ambiguous: both the shipped robot and the robot folder "
                                       f"{here}; for the folder write {here}, for the shipped "
                                       f"robot {shipped.parent}")
    if shipped is not None:
        return shipped
    hint = ""
    if local.is_file():
        hint = f"; for the file here write {here}"
    elif local.is_dir():
        hint = (f"; {here} is a folder without a robot{suffix}" if kind == "robots"
                else f"; {here} is a folder")
    raise ConfigError(field, text, f"unknown name; known: {', '.join(known) or 'none'}{hint}")
