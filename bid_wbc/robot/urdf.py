"""The URDF read before Pinocchio reads it: :func:`inspect_urdf` checks the XML (links, joints,
one root and no loops, an ``<inertial>`` with mass > 0 on every moving link, no collision
geometry on massless fixed links, mesh files that exist) and returns the tree
(:class:`UrdfInfo`, :class:`UrdfLink`: masses, collision spheres); :func:`resolve_mesh` finds the
file of a URDF mesh.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from .packages import package_share_dirs


@dataclass(frozen=True)
class UrdfLink:
    """What the loader needs of one URDF link.

    Attributes:
        name: link name.
        mass: mass of its ``<inertial>`` [kg]; None when it has none.
        spheres: collision spheres: ((3,) centre in the link frame [m], radius [m]).
        n_collision: number of ``<collision>`` elements (any geometry).
    """

    name: str
    mass: float | None
    spheres: tuple[tuple[np.ndarray, float], ...]
    n_collision: int


@dataclass(frozen=True)
class UrdfInfo:
    """The URDF's tree as read by :func:`inspect_urdf`.

    Attributes:
        links: link name -> :class:`UrdfLink`.
        joints: joint name -> (type, parent link, child link).
        parent_joint: child link -> the joint that carries it.
        root: the root link.
        meshes: the mesh files referenced (resolved absolute paths).
    """

    links: dict[str, UrdfLink]
    joints: dict[str, tuple[str, str, str]]
    parent_joint: dict[str, str]
    root: str
    meshes: tuple[Path, ...]


_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


def resolve_mesh(filename: str, urdf_path: Path) -> Path | None:
    """The file of a URDF mesh ``filename`` (``package://pkg/rest``, ``file://``, relative to the
    URDF or absolute); None when no such file exists.

    ``package://pkg/rest`` is looked for in the URDF's folder and its parents: a folder named
    ``pkg`` (``<folder>/rest``), a sub-folder ``pkg`` (``<folder>/pkg/rest``), or ``rest`` itself
    relative to the URDF's folder; then as ``<share>/pkg/rest`` in :func:`package_share_dirs`.
    """
    urdf_dir = Path(urdf_path).resolve().parent
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        candidates = [urdf_dir / rest]
        for folder in (urdf_dir, *urdf_dir.parents):
            if folder.name == package:
                candidates.append(folder / rest)
            candidates.append(folder / package / rest)
        for path in candidates:
            if path.is_file():
                return path.resolve()
        candidates = [folder / package / rest for folder in package_share_dirs()]
    else:
        path = Path(filename)
        candidates = [path if path.is_absolute() else urdf_dir / path]
    for candidate in candidates:
        if candidate.is_file():
            return candidate.resolve()
    return None


def absolute_meshes(meshes, urdf_path: Path, source: str | None = None) -> None:
    """Rewrite each ``<mesh>`` element's ``filename`` as the absolute path of its file
    (:func:`resolve_mesh`); a ConfigError naming ``urdf`` when one is not found."""
    for mesh in meshes:
        filename = mesh.get("filename", "")
        path = resolve_mesh(filename, urdf_path)
        if path is None:
            raise ConfigError("urdf", str(urdf_path), f"mesh file {filename!r} not found", source)
        mesh.set("filename", str(path))


def _vector(element: ET.Element | None, attribute: str, what: str, urdf_name: str,
            source: str) -> np.ndarray:
    text = element.get(attribute) if element is not None else None
    if text is None:
        return np.zeros(3)
    try:
        values = np.array([float(x) for x in text.split()])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise ConfigError("urdf", urdf_name, f"{what}: {attribute}={text!r} is not 3 finite numbers",
                          source)
    return values


def inspect_urdf(urdf_path: Path, urdf_name: str | None = None, source: str | None = None) -> UrdfInfo:
    """Read the URDF's XML and report its first problem as one ConfigError (field ``urdf``).

    Checks: well-formed XML with a ``<robot>`` root; named, unique links and joints; joint types;
    parent and child links that exist; one root link and no loops; an ``<inertial>`` with a
    finite mass > 0 on every link with a moving (non-fixed) joint; no collision geometry on a
    fixed link without ``<inertial>`` (MuJoCo would give it the geometry's mass, Pinocchio none);
    mesh files that exist.
    """
    urdf_name = urdf_name or str(urdf_path)
    try:
        root = ET.parse(urdf_path).getroot()
    except ET.ParseError as exc:
        raise ConfigError("urdf", urdf_name, f"not a valid URDF (XML error: {exc})", source) from None
    if root.tag != "robot":
        raise ConfigError("urdf", urdf_name, f"not a valid URDF (root element <{root.tag}>, "
                          "expected <robot>)", source)
    links: dict[str, UrdfLink] = {}
    meshes: list[Path] = []
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise ConfigError("urdf", urdf_name, "a <link> has no name", source)
        if name in links:
            raise ConfigError("urdf", urdf_name, f"link {name!r} is defined twice", source)
        mass = None
        inertial = element.find("inertial")
        if inertial is not None:
            mass_element = inertial.find("mass")
            try:
                mass = float(mass_element.get("value")) if mass_element is not None else math.nan
            except (TypeError, ValueError):
                mass = math.nan
        spheres = []
        collisions = element.findall("collision")
        for collision in collisions:
            sphere = collision.find("geometry/sphere")
            if sphere is not None:
                centre = _vector(collision.find("origin"), "xyz", f"link {name!r} collision",
                                 urdf_name, source)
                try:
                    radius = float(sphere.get("radius", "nan"))
                except ValueError:
                    radius = math.nan
                if not (math.isfinite(radius) and radius > 0):
                    raise ConfigError("urdf", urdf_name, f"link {name!r}: collision sphere radius "
                                      f"{sphere.get('radius')!r} must be > 0", source)
                spheres.append((centre, radius))
        for geometry in (*element.findall("visual/geometry/mesh"),
                         *element.findall("collision/geometry/mesh")):
            filename = geometry.get("filename", "")
            path = resolve_mesh(filename, urdf_path)
            if path is None:
                raise ConfigError("urdf", urdf_name, f"link {name!r}: mesh file {filename!r} not "
                                  f"found (relative to {Path(urdf_path).parent})", source)
            meshes.append(path)
        if mass is not None and not (math.isfinite(mass) and mass >= 0):
            shown = mass_element.get("value") if mass_element is not None else None
            raise ConfigError("urdf", urdf_name, f"link {name!r}: <mass value={shown!r}> must be "
                              "a finite number >= 0 [kg]", source)
        links[name] = UrdfLink(name, mass, tuple(spheres), len(collisions))
    if not links:
        raise ConfigError("urdf", urdf_name, "not a valid URDF (no <link>)", source)

    joints: dict[str, tuple[str, str, str]] = {}
    parent_joint: dict[str, str] = {}
    for element in root.findall("joint"):
        name = element.get("name")
        kind = element.get("type")
        if not name:
            raise ConfigError("urdf", urdf_name, "a <joint> has no name", source)
        if name in joints:
            raise ConfigError("urdf", urdf_name, f"joint {name!r} is defined twice", source)
        if kind not in _JOINT_TYPES:
            raise ConfigError("urdf", urdf_name, f"joint {name!r}: type {kind!r} is not one of "
                              f"{', '.join(_JOINT_TYPES)}", source)
        ends = []
        for tag in ("parent", "child"):
            end = element.find(tag)
            link = end.get("link") if end is not None else None
            if link not in links:
                raise ConfigError("urdf", urdf_name, f"joint {name!r}: {tag} link {link!r} does not "
                                  f"exist; links: {', '.join(links)}", source)
            ends.append(link)
        parent, child = ends
        if child in parent_joint:
            raise ConfigError("urdf", urdf_name, f"link {child!r} is the child of two joints "
                              f"({parent_joint[child]!r}, {name!r})", source)
        joints[name] = (kind, parent, child)
        parent_joint[child] = name
    roots = [link for link in links if link not in parent_joint]
    if len(roots) != 1:
        raise ConfigError("urdf", urdf_name, f"must have exactly one root link (a link that is no "
                          f"joint's child), found {len(roots)}: {', '.join(roots) or 'none'}", source)
    for link in links:  # every link must reach the root (no loops)
        seen, current = set(), link
        while current in parent_joint:
            if current in seen:
                raise ConfigError("urdf", urdf_name, f"the joints form a loop through link "
                                  f"{link!r}", source)
            seen.add(current)
            current = joints[parent_joint[current]][1]

    for name, link in links.items():
        if name not in parent_joint:
            continue
        joint, (kind, _, _) = parent_joint[name], joints[parent_joint[name]]
        if kind != "fixed" and not (link.mass is not None and math.isfinite(link.mass)
                                    and link.mass > 0):
            what = "has no <inertial>" if link.mass is None else f"has mass {link.mass!r}"
            raise ConfigError("urdf", urdf_name, f"link {name!r} (moving joint {joint!r}) {what}: "
                              "every moving link needs an <inertial> with mass > 0", source)
        if kind == "fixed" and link.mass is None and link.n_collision:
            raise ConfigError("urdf", urdf_name, f"link {name!r} (fixed joint {joint!r}) has "
                              "collision geometry but no <inertial>: MuJoCo would give it the "
                              "geometry's mass, Pinocchio none; add an <inertial> or move the "
                              "collision to the parent link", source)
    return UrdfInfo(links, joints, parent_joint, roots[0], tuple(meshes))
