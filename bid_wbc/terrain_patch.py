"""A stone or box of a terrain (:mod:`bid_wbc.terrain`) and its plane geometry: distances,
the nearest point inside it, and the nearest outside it (an obstacle's footholds)."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Patch:
    """A raised (or lowered) horizontal patch: a disc (``radius``) or an axis-aligned rectangle
    (``half`` half-sizes), top at ``height`` [m]."""

    centre: tuple[float, float]
    height: float
    radius: float | None = None
    half: tuple[float, float] | None = None
    foothold: bool = True
    """False: an obstacle, never a foothold (a box with ``foothold = false``)."""

    def signed_distance(self, x: float, y: float) -> float:
        """Distance [m] from (x, y) to the patch's edge, negative inside."""
        dx, dy = x - self.centre[0], y - self.centre[1]
        if self.radius is not None:
            return math.hypot(dx, dy) - self.radius
        qx, qy = abs(dx) - self.half[0], abs(dy) - self.half[1]
        outside = math.hypot(max(qx, 0.0), max(qy, 0.0))
        return outside + min(max(qx, qy), 0.0)

    def nearest_inside(self, x: float, y: float, margin: float,
                       per_axis: tuple[float, float] | None = None) -> tuple[float, float]:
        """The point at least ``margin`` inside the edge nearest to (x, y) (the centre when the
        patch is smaller than the margin); a rectangle with ``per_axis`` (mx, my) [m]: at least
        mx inside its x edges and my inside its y edges."""
        cx, cy = self.centre
        dx, dy = x - cx, y - cy
        if self.radius is not None:
            r = max(self.radius - margin, 0.0)
            d = math.hypot(dx, dy)
            if d <= r:
                return x, y
            return cx + dx * r / d, cy + dy * r / d
        mx, my = (margin, margin) if per_axis is None else per_axis
        hx, hy = max(self.half[0] - mx, 0.0), max(self.half[1] - my, 0.0)
        return cx + min(max(dx, -hx), hx), cy + min(max(dy, -hy), hy)

    def off_obstacle(self, x: float, y: float, margin: float,
                     ahead: tuple[float, float] | None,
                     prior: tuple[float, float] | None = None) -> tuple[float, float]:
        """A rectangle's point at least ``margin`` outside it: across the nearest side, or with
        a travel direction ``ahead`` (dx, dy), along it across the side the travel leaves the
        rectangle by (the foot goes over the obstacle, not back).  With ``prior`` ((x, y) [m],
        the foot before this one) too, the nearer of that exit and the one back along the
        travel, where the one back still lies ahead of ``prior``."""
        if ahead is None or (ahead[0] == 0.0 and ahead[1] == 0.0):
            return self.nearest_outside(x, y, margin)
        ux, uy = ahead
        t = self._exit(x, y, ux, uy, margin)
        if prior is not None:
            back = self._exit(x, y, -ux, -uy, margin)
            bx, by = x - ux * back, y - uy * back
            if back < t and (bx - prior[0]) * ux + (by - prior[1]) * uy > 0.0:
                return bx, by
        return x + ux * t, y + uy * t

    def _exit(self, x: float, y: float, ux: float, uy: float, margin: float) -> float:
        """The distance (in units of |(ux, uy)|) from (x, y) along (ux, uy) to where it leaves
        the rectangle grown by ``margin`` [m] (the nearest exit of the slabs; 0 outside)."""
        cx, cy = self.centre
        hx, hy = self.half[0] + margin, self.half[1] + margin
        exits = [t for t in ((cx + math.copysign(hx, ux) - x) / ux if ux else math.inf,
                             (cy + math.copysign(hy, uy) - y) / uy if uy else math.inf) if t >= 0]
        return min(exits) if exits else 0.0

    def nearest_outside(self, x: float, y: float, margin: float) -> tuple[float, float]:
        """The point at least ``margin`` outside the edge nearest to (x, y) (rectangles: across
        the nearest side)."""
        cx, cy = self.centre
        dx, dy = x - cx, y - cy
        if self.radius is not None:
            r = self.radius + margin
            d = math.hypot(dx, dy)
            if d >= r:
                return x, y
            if d == 0.0:
                return cx + r, cy
            return cx + dx * r / d, cy + dy * r / d
        hx, hy = self.half[0] + margin, self.half[1] + margin
        if abs(dx) >= hx or abs(dy) >= hy:
            return x, y
        if hx - abs(dx) <= hy - abs(dy):
            return cx + math.copysign(hx, dx if dx else 1.0), y
        return x, cy + math.copysign(hy, dy if dy else 1.0)
