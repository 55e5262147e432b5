"""Terrain: the ground height under any point and the footholds a foot may land on.

A scenario's ``[terrain]`` table (see :func:`terrain_from_table`) gives one of four kinds;
heights are world z [m], the path runs along +x:

* ``flat`` (default): the template's flat floor ``template.z_floor``, nothing else.  A run with
  ``kind = "flat"`` is the run without a ``[terrain]`` table, to the bit.
* ``steps``: ``steps = [[x_start, x_end, height], ...]`` (non-overlapping, x_start < x_end): the
  ground is ``height`` for x_start <= x < x_end and ``floor`` elsewhere (stairs, a curb).
* ``stones``: stepping stones ``[[terrain.stone]]`` with ``centre = [x, y]``, ``height`` and
  either ``radius`` (a disc) or ``size = [lx, ly]`` (a rectangle), or a seeded random row
  ``[terrain.random]`` (:func:`random_stones`: discs or rectangles, centre ``spacing`` or edge
  to edge ``gap``); between them the ground is a void at
  ``gap_depth``.
* ``boxes``: boxes ``[[terrain.box]]`` with ``centre = [x, y]``, ``size = [lx, ly]`` and the
  ``height`` of their top, standing on the ``floor``.  A box with ``foothold = false`` is an
  obstacle (a hurdle): it is ground for the plant and for the swing feet, which clear it, but
  no foot lands on it or within ``margin`` of it, and the flight that crosses it has its apex
  Delta z_apex,des above its top (:meth:`Terrain.obstacle_top`).

``margin`` [m] (default 0.05): a foothold keeps at least this distance from every edge where
the ground height changes (:meth:`Terrain.foothold`).  A stone or box and its geometry:
:class:`~bid_wbc.terrain_patch.Patch`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError
from .terrain_patch import Patch
from .tomlio import check_keys, finite_float, number

KINDS = ("flat", "steps", "stones", "boxes")
DEFAULT_MARGIN = 0.05
MAX_ITEMS = 10_000
"""Most steps, stones or boxes of one terrain."""
_FEW_PATCHES = 8
"""Up to this many patches :meth:`Terrain.height` measures each in turn; beyond, only those
whose box holds the point."""
OBSTACLE_STEP = 0.02
"""Spacing of the samples along a step's line that :meth:`Terrain.obstacle_top` checks [m]."""


@dataclass(frozen=True)
class Terrain:
    """The ground of a run (see the module docstring); ``floor`` [m] is the ground where no step,
    stone or box is (the void's depth for stones)."""

    kind: str = "flat"
    floor: float = 0.0
    steps: tuple[tuple[float, float, float], ...] = ()
    patches: tuple[Patch, ...] = ()
    margin: float = DEFAULT_MARGIN
    obstacle_margin: float | None = None  # [m] footholds from an obstacle (None: margin)
    # [m] (along x, along y) footholds inside a rectangular stone's edges (None: margin)
    stone_margin: tuple[float, float] | None = None
    # [m] (x, y) on stones, a sensed stance's mean CMP within this of its foot (None: on it)
    sole_cop: tuple[float, float] | None = None
    _edges: np.ndarray = field(default=None, repr=False, compare=False)  # type: ignore[assignment]
    _obstacles: tuple = field(default=(), repr=False, compare=False)
    # per patch: centre x, y and extent along x, y (half sizes, or the radius twice) [m]
    _extents: np.ndarray = field(default=None, repr=False, compare=False)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError("terrain.kind", self.kind, f"one of {', '.join(KINDS)}")
        if self.steps:
            edges = sorted({x for x0, x1, _ in self.steps for x in (x0, x1)})
            object.__setattr__(self, "_edges", np.array(edges))
        object.__setattr__(self, "_obstacles", tuple(p for p in self.patches if not p.foothold))
        object.__setattr__(self, "_extents", np.array(
            [(p.centre[0], p.centre[1], *((p.radius, p.radius) if p.radius is not None else p.half))
             for p in self.patches], dtype=float).reshape(-1, 4))

    @property
    def is_flat(self) -> bool:
        """True for the template's flat floor (no terrain machinery at all)."""
        return self.kind == "flat"

    def height(self, x: float, y: float) -> float:
        """Ground height z [m] under (x, y)."""
        for x0, x1, h in self.steps:
            if x0 <= x < x1:
                return h
        patches = self.patches
        if len(patches) > _FEW_PATCHES:  # only those whose box holds (x, y), in order
            cx, cy, ex, ey = self._extents.T
            holds = (np.abs(x - cx) <= ex) & (np.abs(y - cy) <= ey)
            patches = [patches[i] for i in np.flatnonzero(holds).tolist()]
        for patch in patches:
            if patch.signed_distance(x, y) <= 0.0:
                return patch.height
        return self.floor

    def heights(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground heights z [m] under the points (``x``, ``y``) [m] (arrays of one shape):
        :meth:`height` of each point, vectorised."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        z = np.full(np.broadcast(x, y).shape, self.floor)
        done = np.zeros(z.shape, dtype=bool)
        for x0, x1, h in self.steps:
            here = ~done & (x >= x0) & (x < x1)
            z[here], done = h, done | here
        for patch in self._patches_over(x, y):
            dx, dy = x - patch.centre[0], y - patch.centre[1]
            if patch.radius is not None:
                inside = dx * dx + dy * dy <= patch.radius * patch.radius
            else:
                inside = (np.abs(dx) <= patch.half[0]) & (np.abs(dy) <= patch.half[1])
            here = ~done & inside
            z[here], done = patch.height, done | here
        return z

    def _patches_over(self, x: np.ndarray, y: np.ndarray) -> list[Patch]:
        """The patches, in order, whose bounding box meets that of the points (``x``, ``y``):
        the only ones that may lie under any of them."""
        if not self.patches or not x.size:
            return []
        cx, cy, ex, ey = self._extents.T
        meets = (cx - ex <= x.max()) & (cx + ex >= x.min()) & \
            (cy - ey <= y.max()) & (cy + ey >= y.min())
        return [self.patches[i] for i in np.flatnonzero(meets)]

    def nearest_patch(self, x: float, y: float) -> int:
        """Index of the patch whose edge is nearest to (x, y) (inside counts as negative; the
        first of equals), as the least :meth:`Patch.signed_distance`: only the patches whose
        lower bound max(|dx| - e_x, |dy| - e_y) (the extents) is not above the best distance so
        far are measured."""
        cx, cy, ex, ey = self._extents.T
        bound = np.maximum(np.abs(x - cx) - ex, np.abs(y - cy) - ey)
        best, best_index = math.inf, -1
        for i in np.argsort(bound, kind="stable").tolist():
            if bound[i] > best:
                break
            d = self.patches[i].signed_distance(x, y)
            if d < best or (d == best and i < best_index):
                best, best_index = d, i
        return best_index

    @property
    def obstacles(self) -> tuple[Patch, ...]:
        """The patches no foot may land on (boxes with ``foothold = false``)."""
        return self._obstacles

    def obstacle_top(self, start, end) -> float:
        """The highest top [m] of an obstacle that the straight line from ``start`` to ``end``
        ((x, y) [m]: one foothold and the next) passes over; -inf when it crosses none."""
        top = -math.inf
        obstacles = self.obstacles
        if not obstacles:
            return top
        (x0, y0), (x1, y1) = (float(start[0]), float(start[1])), (float(end[0]), float(end[1]))
        samples = max(2, int(math.hypot(x1 - x0, y1 - y0) / OBSTACLE_STEP) + 2)
        for k in range(samples):
            s = k / (samples - 1)
            x, y = x0 + (x1 - x0) * s, y0 + (y1 - y0) * s
            for patch in obstacles:
                if patch.height > top and patch.signed_distance(x, y) <= 0.0:
                    top = patch.height
        return top

    def with_margin(self, margin: float, obstacle_margin: float | None = None,
                    stone_margin: tuple[float, float] | None = None,
                    sole_cop: tuple[float, float] | None = None) -> "Terrain":
        """This terrain with footholds ``margin`` [m] from its edges, ``obstacle_margin`` [m]
        from its obstacles and ``stone_margin`` (x, y) [m] inside a rectangular stone's edges
        (None: ``margin``), and ``sole_cop`` (x, y) [m], the room for a sensed stance's mean
        CMP around its foot on stones; the ground is the same."""
        pair = (lambda v: None if v is None else (float(v[0]), float(v[1])))
        return Terrain(self.kind, self.floor, self.steps, self.patches, float(margin),
                       None if obstacle_margin is None else float(obstacle_margin),
                       pair(stone_margin), pair(sole_cop))

    def edge_distance(self, x: float, y: float) -> float:
        """Distance [m] from (x, y) to the nearest edge where the ground height changes
        (inf on flat ground); for stones the distance to the edge of the nearest stone."""
        best = math.inf
        if self._edges is not None:
            best = float(np.min(np.abs(self._edges - x)))
        for patch in self.patches:
            best = min(best, abs(patch.signed_distance(x, y)))
        return best

    def foothold(self, x: float, y: float, prefer: float | None = None,
                 ahead: tuple[float, float] | None = None,
                 prior: tuple[float, float] | None = None) -> tuple[float, float, float]:
        """The foothold (x, y, z) nearest to (x, y) that keeps ``margin`` from every edge.

        Steps: x is moved out of the band |x - edge| < margin to its nearer side.  Stones: the
        nearest point at least ``margin`` inside the nearest stone.  Boxes: a point within
        ``margin`` of a box's rim moves onto the box or off it, whichever is nearer.  In such a
        band ``ahead`` (a direction (dx, dy), the travel's) picks the side that lies ahead
        instead of the nearer one, and ``prefer`` [m] the side of that ground height (before
        either).  With ``ahead``, ``prior`` ((x, y) [m], the foot before this one) refines the
        choice: on steps the side behind is kept when the prior foot has not stood on that step
        (a foot on each step in turn, none skipped because its band sent the foot ahead); at a
        box the nearer side is kept when it lies ahead of the prior foot (a foot short of the
        box stays on the floor rather than stretch onto it).  An obstacle: a point on it or within ``margin`` of it moves off it, across
        its nearest side (with ``ahead``: along the travel, across the side it leaves by, or with
        ``prior`` back across the side it entered by where that is nearer and ahead of
        ``prior``), keeping ``obstacle_margin`` (if set) instead of ``margin``.
        """
        m = self.margin
        if self.kind == "steps":
            edges = self._edges
            for k, edge in enumerate(edges):
                if abs(x - edge) < m:
                    below, above = float(edge - m), float(edge + m)
                    x = below if x < edge else above
                    if ahead is not None and ahead[0] != 0.0:
                        forward = ahead[0] > 0.0
                        x = above if forward else below
                        if prior is not None:  # the step behind is new to the feet: stay on it
                            if forward and k > 0 and prior[0] < edges[k - 1]:
                                x = below
                            elif not forward and k + 1 < len(edges) and prior[0] > edges[k + 1]:
                                x = above
                    if prefer is not None and self.height(x, y) != prefer:
                        other = above if x == below else below
                        if self.height(other, y) == prefer:
                            x = other
                    break
        elif self.kind == "stones":
            stone = self.patches[self.nearest_patch(x, y)]
            x, y = stone.nearest_inside(x, y, m, self.stone_margin)
            return x, y, stone.height
        elif self.kind == "boxes":
            clear = m if self.obstacle_margin is None else self.obstacle_margin
            for box in self.patches:
                d = box.signed_distance(x, y)
                if not box.foothold:
                    if d < clear:
                        x, y = box.off_obstacle(x, y, clear, ahead, prior)
                        break
                    continue
                if abs(d) < m:
                    inside = d < 0
                    if ahead is not None:  # the side ahead: into the box if the travel is
                        cx, cy = box.centre
                        inside = (cx - x) * ahead[0] + (cy - y) * ahead[1] > 0.0
                        if prior is not None:  # the nearer side, where it lies ahead of prior
                            near = box.nearest_inside(x, y, m) if d < 0 else \
                                box.nearest_outside(x, y, m)
                            if (near[0] - prior[0]) * ahead[0] + (near[1] - prior[1]) * ahead[1] > 0.0:
                                inside = d < 0
                    if prefer is not None:
                        inside = prefer == box.height
                    x, y = box.nearest_inside(x, y, m) if inside else box.nearest_outside(x, y, m)
                    break
        return x, y, self.height(x, y)

    def to_table(self) -> dict:
        """The ``[terrain]`` table of this terrain (stones listed one by one):
        ``terrain_from_table(t.to_table()) == t``."""
        table: dict = {"kind": self.kind, "margin": self.margin}
        if self.kind == "steps":
            table.update(floor=self.floor, steps=[list(step) for step in self.steps])
        elif self.kind in ("stones", "boxes"):
            items = []
            for p in self.patches:
                item = {"centre": list(p.centre), "height": p.height}
                if p.radius is not None:
                    item["radius"] = p.radius
                else:
                    item["size"] = [2.0 * p.half[0], 2.0 * p.half[1]]
                if not p.foothold:
                    item["foothold"] = False
                items.append(item)
            if self.kind == "stones":
                table.update(gap_depth=self.floor, stone=items)
            else:
                table.update(floor=self.floor, box=items)
        return table

    def offset(self, dz: float) -> "Terrain":
        """This terrain raised by ``dz`` [m] everywhere (the plant's floor under a floor fault)."""
        return Terrain(self.kind, self.floor + dz,
                       tuple((x0, x1, h + dz) for x0, x1, h in self.steps),
                       tuple(Patch(p.centre, p.height + dz, p.radius, p.half, p.foothold)
                             for p in self.patches), self.margin, self.obstacle_margin,
                       self.stone_margin, self.sole_cop)


def terrain_from_json(text: str, source: str = "log['terrain']") -> Terrain:
    """The terrain of a :meth:`Terrain.to_table` written as JSON (a run's log keeps it)."""
    import json

    try:
        table = json.loads(str(text))
    except ValueError as exc:
        raise ConfigError("terrain", str(text)[:80], f"JSON of a [terrain] table ({exc})",
                          source) from None
    return terrain_from_table(table, source)


def flat(z_floor: float = 0.0) -> Terrain:
    """The flat floor at ``z_floor`` [m]."""
    return Terrain("flat", float(z_floor))


def random_stones(count: int = 30, seed: int = 0, radius: float | None = 0.1,
                  spacing: tuple[float, float] = (0.5, 0.9), lateral: float = 0.15,
                  height: float = 0.1, start: float = 0.0,
                  size: tuple[float, float] | None = None,
                  gap: tuple[float, float] | None = None) -> tuple[Patch, ...]:
    """A seeded row of ``count`` stones along +x: the first at x = ``start`` on the path, then
    each ``spacing`` (centre to centre, uniform in [lo, hi]) further, or with ``gap`` each
    separated from the one before by a gap (edge to edge along x, uniform in [lo, hi]); offset
    sideways uniformly within +-``lateral`` and with heights uniform within +-``height`` [m]
    (``numpy.random.default_rng(seed)``).  The stones are discs of ``radius`` [m], or with
    ``size = (lx, ly)`` [m] rectangles (lx along the path)."""
    rng = np.random.default_rng(seed)
    steps = rng.uniform(*(spacing if gap is None else gap), count - 1)
    if gap is not None:  # edge to edge: add the stones' extent along x
        steps = steps + (2.0 * radius if size is None else size[0])
    xs = start + np.concatenate(([0.0], np.cumsum(steps)))
    ys = rng.uniform(-lateral, lateral, count)
    zs = rng.uniform(-height, height, count)
    ys[0] = zs[0] = 0.0  # the run starts on a stone at floor level
    if size is not None:
        half = (0.5 * size[0], 0.5 * size[1])
        return tuple(Patch((float(x), float(y)), float(z), half=half)
                     for x, y, z in zip(xs, ys, zs))
    return tuple(Patch((float(x), float(y)), float(z), radius=radius)
                 for x, y, z in zip(xs, ys, zs))


def _pair(value, name: str, source, positive: bool = False) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ConfigError(name, value, "two numbers", source)
    return tuple(finite_float(v, name, source, minimum=0.0 if positive else None,  # type: ignore
                              strict_min=positive) for v in value)


def _patch(table, name: str, source, round_ok: bool) -> Patch:
    if not isinstance(table, dict):
        raise ConfigError(name, table, "a table with centre, height and "
                          + ("radius or size" if round_ok else "size"), source)
    check_keys(table, {"centre", "height", "radius", "size"} if round_ok
               else {"centre", "height", "size", "foothold"}, name, source)
    if "centre" not in table:
        raise ConfigError(f"{name}.centre", None, "required value is missing", source)
    centre = _pair(table["centre"], f"{name}.centre", source)
    height = number(table, "height", name, source)
    if round_ok and ("radius" in table) == ("size" in table):
        raise ConfigError(f"{name}.radius", table.get("radius"),
                          "give exactly one of radius (a disc) or size = [lx, ly] (a rectangle)",
                          source)
    if round_ok and "radius" in table:
        return Patch(centre, height, radius=number(table, "radius", name, source, minimum=0.0,
                                                     strict_min=True))
    if "size" not in table:
        raise ConfigError(f"{name}.size", None, "required value is missing", source)
    lx, ly = _pair(table["size"], f"{name}.size", source, positive=True)
    foothold = table.get("foothold", True)
    if not isinstance(foothold, bool):
        raise ConfigError(f"{name}.foothold", foothold,
                          "true (a box to land on) or false (an obstacle)", source)
    return Patch(centre, height, half=(0.5 * lx, 0.5 * ly), foothold=foothold)


def _items(table, key: str, source) -> list:
    items = table.get(key, [])
    if not isinstance(items, list):
        raise ConfigError(f"terrain.{key}", items, "an array", source)
    if len(items) > MAX_ITEMS:
        raise ConfigError(f"terrain.{key}", f"{len(items)} items", f"at most {MAX_ITEMS}", source)
    return items


def terrain_from_table(table: dict, source: str | None = None,
                       z_floor: float = 0.0) -> Terrain:
    """Validate a scenario's ``[terrain]`` table (module docstring); every error names the
    field.  ``z_floor``: the default ``floor`` (the template's floor)."""
    if not isinstance(table, dict):
        raise ConfigError("terrain", table, "must be a table", source)
    kind = table.get("kind", "flat")
    if kind not in KINDS:
        raise ConfigError("terrain.kind", kind, f"one of {', '.join(KINDS)}", source)
    common = {"kind", "margin"}
    allowed = {"flat": common, "steps": common | {"steps", "floor"},
               "stones": common | {"stone", "random", "gap_depth"},
               "boxes": common | {"box", "floor"}}[kind]
    check_keys(table, allowed, "terrain", source)
    margin = number(table, "margin", "terrain", source, default=DEFAULT_MARGIN, minimum=0.0)
    if kind == "flat":
        return Terrain("flat", float(z_floor), margin=margin)
    if kind == "steps":
        floor = number(table, "floor", "terrain", source, default=z_floor)
        rows = _items(table, "steps", source)
        if not rows:
            raise ConfigError("terrain.steps", rows,
                              "a non-empty list of [x_start, x_end, height] rows", source)
        steps = []
        for i, row in enumerate(rows):
            name = f"terrain.steps[{i}]"
            if not isinstance(row, list) or len(row) != 3:
                raise ConfigError(name, row, "[x_start, x_end, height] (three numbers)", source)
            x0, x1, h = (finite_float(v, name, source) for v in row)
            if not x1 > x0:
                raise ConfigError(name, row, "x_end must be > x_start", source)
            steps.append((x0, x1, h))
        steps.sort()
        for (a0, a1, _), (b0, _, _), i in zip(steps, steps[1:], range(len(steps))):
            if b0 < a1:
                raise ConfigError("terrain.steps", [list(s) for s in steps[i:i + 2]],
                                  "steps must not overlap", source)
        return Terrain("steps", floor, tuple(steps), margin=margin)
    if kind == "stones":
        gap = number(table, "gap_depth", "terrain", source, default=z_floor - 1.0)
        stones = [_patch(s, f"terrain.stone[{i}]", source, True)
                  for i, s in enumerate(_items(table, "stone", source))]
        if "random" in table:
            gen = table["random"]
            if not isinstance(gen, dict):
                raise ConfigError("terrain.random", gen, "must be a table", source)
            check_keys(gen, {"count", "seed", "radius", "size", "spacing", "gap", "lateral",
                             "height", "start"}, "terrain.random", source)
            for one, other in (("radius", "size"), ("spacing", "gap")):
                if one in gen and other in gen:
                    raise ConfigError(f"terrain.random.{other}", gen[other],
                                      f"give {one} or {other}, not both", source)
            for key in ("count", "seed"):
                value = gen.get(key, 30 if key == "count" else 0)
                if isinstance(value, bool) or not isinstance(value, int) \
                        or not (value >= (2 if key == "count" else 0)) or value > MAX_ITEMS:
                    raise ConfigError(f"terrain.random.{key}", value,
                                      "an integer from 2 to 10000" if key == "count"
                                      else "an integer >= 0", source)
            spacing = _pair(gen.get("spacing", [0.5, 0.9]), "terrain.random.spacing", source,
                            positive=True)
            if spacing[1] < spacing[0]:
                raise ConfigError("terrain.random.spacing", list(spacing), "[min, max], min <= max",
                                  source)
            edge_gap = None
            if "gap" in gen:
                edge_gap = _pair(gen["gap"], "terrain.random.gap", source)
                if not 0.0 <= edge_gap[0] <= edge_gap[1]:
                    raise ConfigError("terrain.random.gap", list(edge_gap),
                                      "[min, max] with 0 <= min <= max [m]", source)
            size = _pair(gen["size"], "terrain.random.size", source, positive=True) \
                if "size" in gen else None
            stones.extend(random_stones(
                gen.get("count", 30), gen.get("seed", 0),
                number(gen, "radius", "terrain.random", source, default=0.1, minimum=0.0,
                       strict_min=True), spacing,
                number(gen, "lateral", "terrain.random", source, default=0.15, minimum=0.0),
                number(gen, "height", "terrain.random", source, default=0.1, minimum=0.0),
                number(gen, "start", "terrain.random", source, default=0.0), size, edge_gap))
        if not stones:
            raise ConfigError("terrain.stone", [], "at least one stone ([[terrain.stone]] or "
                              "[terrain.random])", source)
        if any(s.height <= gap for s in stones):
            low = min(s.height for s in stones)
            raise ConfigError("terrain.gap_depth", gap,
                              f"must be below every stone (lowest top {low:g} m)", source)
        return Terrain("stones", gap, patches=tuple(stones), margin=margin)
    floor = number(table, "floor", "terrain", source, default=z_floor)
    boxes = [_patch(b, f"terrain.box[{i}]", source, False)
             for i, b in enumerate(_items(table, "box", source))]
    if not boxes:
        raise ConfigError("terrain.box", [], "at least one [[terrain.box]]", source)
    return Terrain("boxes", floor, patches=tuple(boxes), margin=margin)
