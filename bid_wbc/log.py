"""The run log: preallocated arrays, one row per control tick, saved as ``log.npz``.

Row k holds the state at time t[k] (before that tick's forces act) and the forces applied from
t[k] to t[k] + dt; SI units, world frame (x forward, y left, z up).  See README "Log and summary".
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

# name -> (per-row shape, dtype, description)
LOG_FIELDS: dict[str, tuple[tuple[int, ...], type, str]] = {
    "t": ((), float, "time [s]"),
    "com_pos": ((3,), float, "CoM position [m]"),
    "com_vel": ((3,), float, "CoM velocity [m/s]"),
    "phase": ((), np.int8, "0 flight, 1 stance"),
    "stance_leg": ((), np.int8, "-1 none, 0 left, 1 right"),
    "foot_pos": ((2, 3), float, "left and right foot position [m]"),
    "f_leg": ((3,), float, "leg force applied on the CoM [N]"),
    "f_leg_des": ((3,), float, "template's desired leg force (tick mean) [N]"),
    "f_ext": ((3,), float, "external force (tick mean) [N]"),
    "foot_targets": ((2, 3), float, "the two upcoming foot targets, next first [m]"),
    "target_legs": ((2,), np.int8, "legs of the two upcoming foot targets"),
    "joystick_pos": ((2,), float, "nominal (sway-free) CoM path [m]"),
    "joystick_yaw": ((), float, "nominal heading [rad]"),
    "cmd_vel": ((2,), float, "joystick velocity command, heading frame [m/s]"),
    "cmd_yaw_rate": ((), float, "joystick yaw-rate command [rad/s]"),
    "t_stance": ((), float, "time in stance t_s [s]"),
    "qp_status": ((), np.int8, "whole-body QP status (bid_wbc.wbc.QpStatus; 0 = not run)"),
    "qp_iterations": ((), np.int32, "QP solver iterations"),
    "qp_active": ((), np.int8, "binding QP inequalities: 1 unilateral, 2 friction, 4 force limit, 8 torque limit"),
    "f_contact": ((3,), float, "contact force from the tracker (QP or projection) [N]"),
    "com_td_target": ((3,), float, "template's planned CoM position at the next touch-down [m]"),
}


def multibody_fields(nq: int, nv: int, n_actuated: int) -> dict[str, tuple]:
    """The fields a multibody run adds (same layout as :data:`LOG_FIELDS`)."""
    return {
        "q": ((nq,), float, "Pinocchio configuration"),
        "v": ((nv,), float, "Pinocchio velocity"),
        "tau": ((n_actuated,), float, "joint torques applied [N m]"),
        "foot_contact": ((2,), np.int8, "simulator's contact flags of the left and right foot"),
        "foot_force": ((2, 3), float, "measured ground force on each foot [N]"),
        "foot_force_qp": ((2, 3), float, "the QP's planned ground force on each foot [N]"),
    }


class LogBuffer:
    """Preallocated log of ``capacity`` ticks; ``plan_points`` > 0 adds ``com_plan``; ``extra``
    adds fields (e.g. :func:`multibody_fields`)."""

    def __init__(self, capacity: int, plan_points: int = 0, extra: dict | None = None):
        fields = dict(LOG_FIELDS, **(extra or {}))
        self.arrays = {name: np.zeros((capacity,) + shape, dtype=dtype)
                       for name, (shape, dtype, _) in fields.items()}
        if plan_points:
            self.arrays["com_plan"] = np.zeros((capacity, plan_points, 3))
        self.size = 0

    def row(self, k: int) -> dict[str, np.ndarray]:
        """Views of row ``k`` of every array (for live viewers)."""
        return {name: arr[k] for name, arr in self.arrays.items()}

    def finish(self) -> dict[str, np.ndarray]:
        """The filled part of every array."""
        return {name: arr[: self.size] for name, arr in self.arrays.items()}


def save_log(log: dict[str, np.ndarray], path: str | Path) -> Path:
    """Write the log as a compressed ``.npz``."""
    path = Path(path)
    np.savez_compressed(path, **log)
    return path


def load_log(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``log.npz`` written by :func:`save_log`."""
    with np.load(Path(path), allow_pickle=False) as data:
        return {name: data[name] for name in data.files}
