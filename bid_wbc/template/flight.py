"""Ballistic flight prediction, paper eqs. (3)-(7)."""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..floats import floats, new_named_tuple as _new




class FlightPrediction(NamedTuple):
    """Predicted touch-down of a ballistic flight.

    ``dt_touchdown`` [s] from now, CoM ``pos`` [m] and ``vel`` [m/s] at touch-down, and the
    clamped relative touch-down height ``dz_touchdown`` [m] of (7).
    """

    dt_touchdown: float
    pos: np.ndarray
    vel: np.ndarray
    dz_touchdown: float


def time_to_apex(zdot: float, gravity: float) -> float:
    """Delta t_apex = zdot / g (5) [s]; negative when the apex lies in the past."""
    return zdot / gravity


def touchdown_height(z: float, zdot: float, z_floor: float, dz_td_des: float,
                     apex_td_min: float, gravity: float) -> float:
    """Relative touch-down height Delta z_TD (7) [m].

    min(Delta z_TD,des, z - z_floor + zdot^2 / (2 g) - Delta_apex,TD,min): keeps the touch-down at
    least Delta_apex,TD,min below this flight's apex, so that the root of (6) is real.
    """
    below_apex = z - z_floor + zdot * zdot / (2.0 * gravity) - apex_td_min
    return below_apex if below_apex < dz_td_des else dz_td_des  # min(dz_td_des, below_apex)


def time_to_touchdown(z: float, zdot: float, z_td: float, gravity: float) -> float:
    """Delta t_TD = Delta t_apex + sqrt(Delta t_apex^2 + 2 (z - z_TD) / g) (6) [s]."""
    dt_apex = zdot / gravity
    radicand = dt_apex * dt_apex + 2.0 * (z - z_td) / gravity
    return dt_apex + math.sqrt(0.0 if radicand < 0.0 else radicand)  # max(radicand, 0.0)


def predict_touchdown(pos: np.ndarray, vel: np.ndarray, z_floor: float, dz_td_des: float,
                      apex_td_min: float, gravity: float) -> FlightPrediction:
    """Touch-down state of the ballistic flight through (pos, vel), eqs. (3), (4), (6), (7)."""
    dt, pos_td, vel_td, dz_td = touchdown_floats(floats(pos), floats(vel), z_floor, dz_td_des,
                                                 apex_td_min, gravity)
    # FlightPrediction(...), faster
    return _new(FlightPrediction, (dt, np.array(pos_td), np.array(vel_td), dz_td))


def touchdown_floats(pos, vel, z_floor: float, dz_td_des: float, apex_td_min: float,
                     gravity: float, dz_td: float | None = None
                     ) -> tuple[float, tuple, tuple, float]:
    """:func:`predict_touchdown` on Python floats: ``pos``, ``vel`` three floats each [m],
    [m/s]; returns (dt_touchdown [s], CoM position (x, y, z) [m] and velocity [m/s] at the
    touch-down as tuples of floats, dz_touchdown [m]).  ``dz_td``: Delta z_TD (7) of this
    state when the caller has it (:func:`touchdown_height` with the same arguments)."""
    x, y, z = pos
    xdot, ydot, zdot = vel
    if dz_td is None:
        dz_td = touchdown_height(z, zdot, z_floor, dz_td_des, apex_td_min, gravity)
    dt = time_to_touchdown(z, zdot, z_floor + dz_td, gravity)
    return (dt, (x + xdot * dt, y + ydot * dt, z + zdot * dt - 0.5 * gravity * dt * dt),  # (3)
            (xdot, ydot, zdot - gravity * dt), dz_td)  # (4)
