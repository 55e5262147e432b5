"""Reading a closed-loop log and slicing it into per-tick rows.

A log is a dict of numpy arrays (``log.npz``), N ticks, SI units, world frame.  Row k holds the
state at ``t[k]`` and the forces applied from ``t[k]`` to ``t[k] + dt``.  Keys the viewer reads:

=================  ===========  ==================================================
key                shape        meaning
=================  ===========  ==================================================
``t``              (N,)         time [s]
``com_pos``        (N, 3)       CoM position [m]
``foot_pos``       (N, 2, 3)    left, right foot position [m]
``stance_leg``     (N,)         -1 none, 0 left, 1 right
``f_leg``          (N, 3)       leg force on the CoM [N]
``foot_targets``   (N, 2, 3)    the two upcoming foot targets, next first [m]
``joystick_pos``   (N, 2)       nominal CoM path xy [m]
``joystick_yaw``   (N,)         nominal heading [rad]
``com_plan``       (N, P, 3)    optional: planned CoM path sampled at P points [m]
``com_td_target``  (N, 3)       optional: planned CoM position at the next touch-down [m]
=================  ===========  ==================================================

A multibody run (a URDF robot simulated in MuJoCo) adds:

=================  ===========  ==================================================
``q``              (N, nq)      Pinocchio configuration (free flyer: x, y, z, qx, qy, qz, qw,
                                joints) [m, -, rad]
``v``              (N, nv)      optional: Pinocchio velocity [m/s, rad/s]
``tau``            (N, na)      optional: joint torques [N m]
``foot_contact``   (N, 2)       optional: 1 when the foot touches the ground
``foot_force``     (N, 2, 3)    optional: measured ground force on each foot [N]
``robot``          0-d str      the robot's name or ``robot.toml`` path (``load_robot``)
=================  ===========  ==================================================

``foot_pos`` is then the sole centre of each foot.  A log with ``q`` must name a robot that
loads (or the caller overrides it, ``bid-wbc view --robot``), and ``q`` must have that robot's
nq columns, all finite.

A run on terrain adds ``terrain`` (0-d str): the JSON of its ``[terrain]`` table
(:meth:`bid_wbc.terrain.Terrain.to_table`); the viewers draw it (:func:`log_terrain`).

Other per-tick keys (``com_vel``, ``phase``, ``f_leg_des``, ``f_ext``, ``cmd_vel``, ...) pass
through untouched.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import BidError, ConfigError
from ..log import LOG_FIELDS, LogFormatError
from ..log import validate_log as generic_validate
from ..log import load_log as read_log

#: key -> trailing shape (``None`` = any length on that axis) the viewer needs (from the log's
#: own field table, :data:`bid_wbc.log.LOG_FIELDS`).
REQUIRED_KEYS: dict[str, tuple] = {
    key: LOG_FIELDS[key][0]
    for key in ("t", "com_pos", "foot_pos", "stance_leg", "f_leg", "foot_targets",
                "joystick_pos", "joystick_yaw")
}
#: per-tick keys of multibody runs (the ``None`` widths are checked against the robot).
MULTIBODY_KEYS: dict[str, tuple] = {"q": (None,), "v": (None,), "tau": (None,),
                                    "foot_contact": (2,), "foot_force": (2, 3)}
OPTIONAL_KEYS: dict[str, tuple] = {"com_plan": (None, 3), "com_td_target": (3,), **MULTIBODY_KEYS}


def _shape_matches(shape: tuple, expected: tuple) -> bool:
    return len(shape) == len(expected) and all(e is None or s == e for s, e in zip(shape, expected))


def validate_log(log: dict, robot=None, robot_field: str | None = None) -> int:
    """Check the keys and shapes the viewer needs; return the number of ticks N.

    ``robot`` (a name, ``robot.toml`` path or RobotModel) overrides the log's ``robot`` entry of
    a multibody log; see :func:`check_log`.
    """
    return check_log(log, robot, robot_field)[0]


def log_terrain(log: dict):
    """The :class:`bid_wbc.terrain.Terrain` of a log's ``terrain`` entry (a 0-d JSON string of
    its ``[terrain]`` table, written for runs on terrain), or None."""
    if "terrain" not in log:
        return None
    from ..terrain import terrain_from_json

    value = np.asarray(log["terrain"])
    if value.shape != () or value.dtype.kind not in "US":
        raise LogFormatError("log['terrain']", f"{value.dtype} array of shape {value.shape}",
                             "a 0-d string (JSON of the run's [terrain] table)")
    try:
        return terrain_from_json(str(value))
    except ConfigError as exc:
        raise LogFormatError("log['terrain']", str(value)[:80], str(exc)) from None


def check_log(log: dict, robot=None, robot_field: str | None = None):
    """Check the log; return ``(N, robot)`` with the loaded RobotModel of a multibody log (one
    with ``q``), None for a point-mass log (where ``robot`` is ignored).

    Besides the viewer's keys and the robot's widths, the checks of
    :func:`bid_wbc.log.validate_log` (dtypes, finite values, increasing time) apply, so that a
    log built in Python is held to the same rules as a loaded one.

    robot_field:
        How errors name the robot's source (default ``"robot"`` for an override, else
        ``"log['robot']"``); the CLI passes ``"--robot"``.
    """
    missing = [key for key in REQUIRED_KEYS if key not in log]
    if missing:
        raise LogFormatError("log keys", sorted(log), f"missing {missing}; required {list(REQUIRED_KEYS)}")
    n_ticks = int(np.shape(log["t"])[0]) if np.ndim(log["t"]) == 1 else -1
    if n_ticks < 1:
        raise LogFormatError("log['t'].shape", np.shape(log["t"]), "shape (N,) with N >= 1")
    generic_validate(log)
    _check_extent(log)
    log_terrain(log)  # a terrain entry must build its terrain
    for key, trailing in {**REQUIRED_KEYS, **OPTIONAL_KEYS}.items():
        if key not in log:
            continue
        shape = tuple(np.shape(log[key]))
        if shape[:1] != (n_ticks,) or not _shape_matches(shape[1:], trailing):
            want = ", ".join(["N"] + ["P" if e is None else str(e) for e in trailing])
            raise LogFormatError(f"log[{key!r}].shape", shape, f"shape ({want}) with N = {n_ticks}")
    if "q" not in log:
        return n_ticks, None
    model = log_robot(log, robot, robot_field)
    widths = {"q": model.nq, "v": model.nv, "tau": model.n_actuated}
    for key, width in widths.items():
        if key in log and np.shape(log[key])[1] != width:
            raise LogFormatError(f"log[{key!r}].shape", tuple(np.shape(log[key])),
                                 f"shape (N, {width}) for robot {model.name!r}")
    if not np.all(np.isfinite(np.asarray(log["q"], dtype=float))):
        raise LogFormatError("log['q']", "non-finite values", "a finite configuration at every tick")
    return n_ticks, model


MAX_COORDINATE = 1e6
"""Largest |coordinate| [m] of a position the viewer draws (a run at 20 m/s covers 2e4 m in
1000 s)."""
POSITION_KEYS = ("com_pos", "foot_pos", "foot_targets", "joystick_pos", "com_td_target",
                 "com_plan")


def _check_extent(log: dict) -> None:
    """Positions within +-:data:`MAX_COORDINATE` (a diverged run cannot be drawn)."""
    for key in POSITION_KEYS:
        if key not in log:
            continue
        values = np.asarray(log[key], dtype=float)
        big = np.abs(values) > MAX_COORDINATE   # NaN (no plan) compares False
        if big.any():
            index = tuple(int(i) for i in np.argwhere(big)[0])
            raise LogFormatError(f"log[{key!r}]", f"{values[index]:g} at index {index}",
                                 f"positions within +-{MAX_COORDINATE:g} m for the viewer")


def robot_spec(source) -> str | None:
    """The robot name/path stored in a log (0-d string array) or a row; None when absent."""
    if source is None:
        return None
    value = np.asarray(source)
    if value.shape != () or value.dtype.kind not in "US":
        raise LogFormatError("log['robot']", value, "a 0-d string array (the robot's name or path)")
    text = str(value[()])
    return text or None


def log_robot(log: dict, robot=None, robot_field: str | None = None):
    """The RobotModel of a multibody log: ``robot`` (name, path or RobotModel) if given, else
    the log's ``robot`` entry.  Errors name ``robot_field`` and are one line."""
    from ..robot import RobotModel, load_robot

    if isinstance(robot, RobotModel):
        return robot
    if robot is None:
        field = robot_field or "log['robot']"
        robot = robot_spec(log.get("robot"))
        if robot is None:
            raise LogFormatError(field, None, "a multibody log (with q) must name its robot "
                                 "(`bid-wbc view --robot NAME`)")
    else:
        field = robot_field or "robot"
    try:
        return load_robot(robot)
    except (BidError, OSError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise LogFormatError(field, str(robot), f"cannot load that robot ({reason})") from None


def load_log(path, robot=None, robot_field: str | None = None) -> dict:
    """Read ``log.npz`` into a dict of numpy arrays and check it: the archive, dtypes, shapes,
    time and finite values (:func:`bid_wbc.log.load_log`), then what the viewer needs
    (:func:`validate_log`)."""
    log = read_log(Path(path))
    validate_log(log, robot, robot_field)
    return log


def log_row(log: dict, k: int) -> dict:
    """Row k of the log: every per-tick array indexed at k (scalars/metadata are left out)."""
    n_ticks = len(log["t"])
    return {key: value[k] for key, value in log.items()
            if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == n_ticks}


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Tick indices of the frames of a ``fps`` [1/s] animation covering ``t[0] .. t[-1]``.

    Frame i shows the tick nearest to ``t[0] + i / fps``; there are floor(duration * fps) + 1
    frames (the first at t[0], the last within 1/fps of t[-1]).
    """
    if fps <= 0:
        raise ConfigError("fps", fps, "a positive frame rate [1/s]")
    t = np.asarray(t, dtype=float)
    duration = float(t[-1] - t[0])
    n_frames = int(np.floor(duration * fps + 1e-9)) + 1
    times = t[0] + np.arange(n_frames) / fps
    right = np.clip(np.searchsorted(t, times), 1, max(len(t) - 1, 1))
    left = right - 1
    if len(t) == 1:
        return np.zeros(n_frames, dtype=int)
    nearer_left = (times - t[left]) <= (t[right] - times)
    return np.where(nearer_left, left, right).astype(int)


def decimate(points: np.ndarray, t: np.ndarray, period: float) -> np.ndarray:
    """Points of a per-tick array at least ``period`` [s] apart (plus the last one)."""
    if len(t) < 2:
        return points
    step = max(int(round(period / max(float(np.median(np.diff(t))), 1e-9))), 1)
    idx = np.r_[np.arange(0, len(t), step), len(t) - 1]
    return points[np.unique(idx)]
