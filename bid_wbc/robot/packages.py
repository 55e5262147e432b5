"""Where installed packages live: the share folders searched for a URDF named by
``{ package, path }`` in ``robot.toml`` and for the ``package://`` meshes of a URDF.

:func:`package_share_dirs` lists them (``BID_WBC_PACKAGE_PATH``, the environment's
``cmeel.prefix/share`` (pip wheels such as ``example-robot-data``), ``<sys.prefix>/share``,
``AMENT_PREFIX_PATH``, ``ROS_PACKAGE_PATH``); :func:`find_package` finds one package,
:func:`mesh_package_dirs` gives Pinocchio's ``package_dirs`` for a URDF.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path


def package_share_dirs() -> list[Path]:
    """Folders that hold installed packages as ``<folder>/<package>/...``, first match wins.

    In order: the entries of ``BID_WBC_PACKAGE_PATH`` (``os.pathsep``-separated), then for this
    Python environment ``<site-packages>/cmeel.prefix/share`` (where pip wheels built with cmeel,
    e.g. ``example-robot-data``, install their data) and ``<sys.prefix>/share``, then
    ``<prefix>/share`` of every ``AMENT_PREFIX_PATH`` entry and every ``ROS_PACKAGE_PATH`` entry.
    Only existing folders are returned.
    """
    import site
    import sysconfig

    out: list[Path] = []
    for entry in os.environ.get("BID_WBC_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            out.append(Path(entry))
    site_dirs = [sysconfig.get_paths().get("purelib"), sysconfig.get_paths().get("platlib")]
    try:
        site_dirs += site.getsitepackages()
    except AttributeError:  # pragma: no cover - old virtualenv
        pass
    for folder in site_dirs:
        if folder:
            out.append(Path(folder) / "cmeel.prefix" / "share")
    out.append(Path(sys.prefix) / "share")
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry:
            out.append(Path(entry) / "share")
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            out.append(Path(entry))
    unique: list[Path] = []
    for folder in out:
        if folder.is_dir() and folder.resolve() not in unique:
            unique.append(folder.resolve())
    return unique


def find_package(package: str) -> Path | None:
    """The folder of the installed package ``package`` (``<share>/<package>``), or None."""
    for folder in package_share_dirs():
        if (folder / package).is_dir():
            return folder / package
    return None


def mesh_package_dirs(urdf_path: Path) -> list[Path]:
    """Folders for Pinocchio's ``package_dirs`` (``package://pkg/rest`` is ``<dir>/pkg/rest``):
    the URDF's folder and its parents, then :func:`package_share_dirs`."""
    urdf_dir = Path(urdf_path).resolve().parent
    return [urdf_dir, *urdf_dir.parents, *package_share_dirs()]
