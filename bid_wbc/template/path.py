"""The planned CoM path of a template tick, for drawing (the viewer's and the log's ``com_plan``)."""
from __future__ import annotations

import numpy as np

from .polynomials import position_rows


def _ballistic(pos0: np.ndarray, vel0: np.ndarray, duration: float, gravity: float,
               n: int) -> np.ndarray:
    s = np.linspace(0.0, max(duration, 0.0), n)[:, None]
    seg = pos0 + vel0 * s
    seg[:, 2] -= 0.5 * gravity * s[:, 0] ** 2
    return seg


def planned_path(out, t: float, com_pos: np.ndarray, com_vel: np.ndarray,
                 gravity: float, points_per_segment: int = 8) -> np.ndarray:
    """The planned CoM path for drawing of the template tick ``out`` (a
    :class:`~bid_wbc.template.planner.TemplateOutput`), (5 * points_per_segment, 3) [m].

    In stance: the rest of the current stance, its flight, the previewed stance, its flight and
    the second previewed stance.  In flight: the rest of this flight, the previewed stance, its
    flight, the second previewed stance and the flight after it.
    """
    n = points_per_segment
    first, second = out.preview
    if out.stance is not None:
        stance = out.stance
        rest = position_rows(np.linspace(out.t_stance, stance.stance_time, n)) @ stance.coeffs.T
        head = [rest, _ballistic(stance.takeoff_pos, stance.takeoff_vel, stance.flight_time, gravity, n)]
    else:
        head = [_ballistic(np.asarray(com_pos, float), np.asarray(com_vel, float),
                           first.t_start - t, gravity, n)]
    tail = [first.com_path(n),
            _ballistic(first.takeoff_pos, first.takeoff_vel, first.flight_time, gravity, n),
            second.com_path(n)]
    if out.stance is None:
        tail.append(_ballistic(second.takeoff_pos, second.takeoff_vel, second.flight_time, gravity, n))
    return np.vstack(head + tail)
