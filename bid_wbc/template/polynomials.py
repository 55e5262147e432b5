"""Time-mapping rows of the polynomial CoM encoding, paper eq. (2).

A stance trajectory sigma(t) = t_sigma(t)^T p_sigma with p_sigma holding the six coefficients
[p0, ..., p5] (sigma in {x, y, z}; the vertical polynomial is a quartic, so its p5 is 0).
"""
from __future__ import annotations

import numpy as np

N_COEFFS = 6


def position_row(t: float) -> np.ndarray:
    """t_sigma^T(t) = [1, t, t^2, t^3, t^4, t^5] (2), maps p to position [m]."""
    return np.array([1.0, t, t * t, t**3, t**4, t**5])


def velocity_row(t: float) -> np.ndarray:
    """t_sigma_dot^T(t) = [0, 1, 2t, 3t^2, 4t^3, 5t^4] (2), maps p to velocity [m/s]."""
    return np.array([0.0, 1.0, 2.0 * t, 3.0 * t * t, 4.0 * t**3, 5.0 * t**4])


def acceleration_row(t: float) -> np.ndarray:
    """t_sigma_ddot^T(t) = [0, 0, 2, 6t, 12t^2, 20t^3] (2), maps p to acceleration [m/s^2]."""
    return np.array([0.0, 0.0, 2.0, 6.0 * t, 12.0 * t * t, 20.0 * t**3])


def position_rows(times: np.ndarray) -> np.ndarray:
    """Stacked position rows, shape (len(times), 6)."""
    return np.power.outer(np.asarray(times, dtype=float), np.arange(N_COEFFS))


def velocity_rows(times: np.ndarray) -> np.ndarray:
    """Stacked velocity rows, shape (len(times), 6)."""
    times = np.asarray(times, dtype=float)
    rows = np.zeros((times.size, N_COEFFS))
    for i in range(1, N_COEFFS):
        rows[:, i] = i * times ** (i - 1)
    return rows


def acceleration_rows(times: np.ndarray) -> np.ndarray:
    """Stacked acceleration rows, shape (len(times), 6)."""
    times = np.asarray(times, dtype=float)
    rows = np.zeros((times.size, N_COEFFS))
    for i in range(2, N_COEFFS):
        rows[:, i] = i * (i - 1) * times ** (i - 2)
    return rows

