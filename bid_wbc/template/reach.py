"""The leg's reach: where a stance foot of a robot with legs can be, relative to its CoM.

The paper's point mass has no legs: the foot goes wherever the dead-beat stance puts its mean
CMP (22).  A robot's foot must be reachable at touch-down and at take-off, and a foot cannot
cross far under the body to the other leg's side.  :class:`FootReach` is that region, in the
heading frame of the stance (x along the heading, y to the left):

* along the heading, the foot lies at most ``forward`` [m] ahead of the CoM at touch-down and at
  most ``forward`` behind the CoM at take-off (estimated as the touch-down CoM moved by
  chidot_TD T_s, the stance's displacement at the touch-down velocity);
* across, relative to the middle of those two CoM positions, a left foot lies between
  ``inward`` [m] to the right of it and ``outward`` [m] to the left (mirrored for the right).

A stance whose mean CMP falls outside is re-planned with the foot on the region's nearest point
(:func:`bid_wbc.template.stance.plan_stance`'s ``foothold``): its next touch-down target
chi_TD,2,des moves to what that foot can give, and the rest of the correction is left to the
stances after it, each planned dead-beat again from its own touch-down.  Without a reach (the
paper's point mass) the template is unchanged.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from .steering import LEFT

FootholdFn = Callable[[np.ndarray], tuple[float, float]]
"""mean CMP (2,) [m] of a planned stance (an array or a tuple of two floats) -> the foothold
(x, y) [m] it must move to."""


class FootReach(NamedTuple):
    """The reachable region of a stance foot [m] (see the module)."""

    forward: float
    inward: float
    outward: float

    @classmethod
    def of(cls, params) -> "FootReach | None":
        """The reach of :class:`~bid_wbc.config.TemplateParams` ``reach_*``; None without one
        (the paper's point mass)."""
        if params.reach_forward is None:
            return None
        return cls(float(params.reach_forward), float(params.reach_inward),
                   float(params.reach_outward))

    def foothold(self, leg: int, pos_td: np.ndarray, vel_td: np.ndarray, yaw: float,
                 stance_time: float) -> FootholdFn:
        """The foothold function of a stance of ``leg`` from the touch-down CoM state
        ``pos_td``, ``vel_td`` (3,) [m, m/s], heading ``yaw`` [rad]: the mean CMP (2,) [m]
        itself when it is reachable, else the region's nearest point."""
        # on Python floats: the numbers of the same expressions on numpy's arrays and scalars
        # (numpy's cos and sin, as they were)
        c, s = float(np.cos(yaw)), float(np.sin(yaw))
        x_td, y_td = float(pos_td[0]), float(pos_td[1])
        step_x, step_y = float(vel_td[0]) * stance_time, float(vel_td[1]) * stance_time
        step_x, step_y = c * step_x + s * step_y, -s * step_x + c * step_y  # heading frame
        x_low, x_high = min(step_x - self.forward, self.forward), self.forward
        side = 1.0 if leg == LEFT else -1.0
        y_mid = 0.5 * step_y
        y_low, y_high = sorted((y_mid - side * self.inward, y_mid + side * self.outward))

        def foothold(cmp_mean) -> tuple[float, float]:
            cmp_x, cmp_y = float(cmp_mean[0]), float(cmp_mean[1])
            rel_x, rel_y = cmp_x - x_td, cmp_y - y_td
            x = c * rel_x + s * rel_y
            y = -s * rel_x + c * rel_y
            x_in = min(max(x, x_low), x_high)
            y_in = min(max(y, y_low), y_high)
            if x_in == x and y_in == y:
                return cmp_x, cmp_y
            return x_td + c * x_in - s * y_in, y_td + s * x_in + c * y_in
        return foothold


def within(centre: np.ndarray, radius: float):
    """The foothold function that moves a mean CMP (2,) [m] to within ``radius`` [m] of
    ``centre`` (2,) [m] along the line between them."""
    def foothold(cmp_mean: np.ndarray) -> tuple[float, float]:
        miss = np.asarray(cmp_mean, dtype=float) - centre
        size = float(np.hypot(*miss))
        if size <= radius:
            return float(cmp_mean[0]), float(cmp_mean[1])
        point = centre + miss * (radius / size)
        return float(point[0]), float(point[1])
    return foothold
