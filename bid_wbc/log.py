"""The run log: preallocated arrays, one row per control tick, saved as ``log.npz``.

Row k holds the state at time t[k] (before that tick's forces act) and the forces applied from
t[k] to t[k] + dt; SI units, world frame (x forward, y left, z up).  See docs/log.md.
"""
from __future__ import annotations

import math
import os
import tempfile
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .errors import BidError

MAX_LOG_TICKS = 10_000_000
"""Most ticks a log may hold when loaded (the run's own cap, ``RunOptions.max_ticks``, is lower)."""
MAX_LOG_STEP = 0.02
"""Largest time step between two rows of a loaded log [s] (a scenario's largest ``dt``)."""
NAN_MEANS_NONE = frozenset({"com_td_target", "com_plan"})
"""Keys where NaN rows mean "no plan yet" (still never infinite)."""
MAX_LOG_BYTES = 4 * 2**30
"""Largest uncompressed size of a loaded log [bytes]."""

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


FAULT_FIELDS: dict[str, tuple[tuple[int, ...], type, str]] = {
    "com_pos_meas": ((3,), float, "CoM position the controller saw (runs with faults) [m]"),
    "com_vel_meas": ((3,), float, "CoM velocity the controller saw (runs with faults) [m/s]"),
}
"""The fields a run with fault models adds (:mod:`bid_wbc.sim.faults`); ``com_pos``,
``com_vel`` stay the true state."""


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


class LogFormatError(BidError, ValueError):
    """A log file is damaged, lacks a key, or holds an array of the wrong dtype, shape or values.

    The message names the key (``field``), what was found and what is allowed.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r}: {allowed}")


def all_fields(log: dict | None = None) -> dict[str, tuple]:
    """The field table of a log: :data:`LOG_FIELDS`, the multibody fields (widths ``None``,
    set by the robot), the fault fields and ``com_plan`` (P points)."""
    fields = dict(LOG_FIELDS, **FAULT_FIELDS)
    fields.update({name: ((None,), dtype, text) for name, (_, dtype, text)
                   in multibody_fields(0, 0, 0).items() if name in ("q", "v", "tau")})
    fields.update({name: spec for name, spec in multibody_fields(0, 0, 0).items()
                   if name not in fields})
    fields["com_plan"] = ((None, 3), float, "planned CoM path [m]")
    return fields


def save_log(log: dict[str, np.ndarray], path: str | Path) -> Path:
    """Write the log as a compressed ``.npz``, atomically: a temporary file in the same folder,
    renamed over ``path`` once complete (an interrupted save leaves no partial file)."""
    path = Path(path)
    handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as out:
            np.savez_compressed(out, **log)
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise
    return path


def load_log(path: str | Path, validate: bool = True) -> dict[str, np.ndarray]:
    """Read a ``log.npz`` written by :func:`save_log` and (``validate``) check it with
    :func:`validate_log`.

    Raises :class:`LogFormatError`, one line naming the file or the key, for a missing file, a
    damaged archive (not a zip, truncated, a bad CRC, an array header that claims more data than
    its member holds), members that are not numeric or string arrays (pickled objects are never
    loaded), and every check of :func:`validate_log`.
    """
    log = _read_npz(Path(path))
    if validate:
        validate_log(log)
    return log


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` archive, its integrity checked first (zip structure, CRCs)."""
    where = str(path)
    if not path.is_file():
        raise LogFormatError("log path", where, "an existing .npz file written by `bid-wbc run`")
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
            size = sum(member.file_size for member in members)
            if size > MAX_LOG_BYTES:
                raise LogFormatError("log path", where, f"holds {size:,} bytes uncompressed; at "
                                     f"most {MAX_LOG_BYTES:,}")
            bad = archive.testzip()
    except (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, OSError, ValueError,
            NotImplementedError, RuntimeError) as exc:
        raise LogFormatError("log path", where, f"not a readable .npz archive "
                             f"({_reason(exc)})") from None
    if bad is not None:
        raise LogFormatError("log path", where, f"damaged archive (member {bad!r} fails its "
                             "CRC check)")
    names = [member.filename for member in members]
    if not names or not all(name.endswith(".npy") for name in names):
        odd = next((name for name in names if not name.endswith(".npy")), None)
        raise LogFormatError("log path", where, "not a .npz archive of arrays "
                             + (f"(member {odd!r})" if odd else "(empty archive)"))
    try:
        with zipfile.ZipFile(path) as archive:
            return {member.filename[:-4]: _read_member(archive, member, where)
                    for member in members}
    except LogFormatError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error, TypeError,
            RuntimeError, MemoryError) as exc:
        raise LogFormatError("log path", where, f"damaged array data ({_reason(exc)})") from None


def _read_member(archive: zipfile.ZipFile, member: zipfile.ZipInfo, where: str) -> np.ndarray:
    """One ``.npy`` member: its header checked against its size before any data is read."""
    from numpy.lib import format as npy

    name = member.filename[:-4]
    with archive.open(member) as handle:
        version = npy.read_magic(handle)
        header = {(1, 0): npy.read_array_header_1_0, (2, 0): npy.read_array_header_2_0}.get(version)
        if header is None:
            raise LogFormatError(f"log[{name!r}]", f"npy format {version}", "format 1.0 or 2.0")
        shape, fortran, dtype = header(handle)
        if dtype.hasobject:
            raise LogFormatError(f"log[{name!r}]", "Python objects (pickled data)",
                                 "arrays of numbers (or a string for 'robot')")
        if dtype.kind not in "biufUS":
            raise LogFormatError(f"log[{name!r}].dtype", str(dtype),
                                 "numbers (or a string for 'robot')")
        count = math.prod(shape)
        if count * dtype.itemsize > member.file_size:
            raise LogFormatError(f"log[{name!r}]", f"shape {shape} of {dtype}",
                                 f"more data than the member holds ({member.file_size:,} bytes)")
        data = handle.read(count * dtype.itemsize)
        if len(data) != count * dtype.itemsize:
            raise LogFormatError(f"log[{name!r}]", f"{len(data):,} bytes",
                                 f"{count * dtype.itemsize:,} bytes of array data")
    array = np.frombuffer(data, dtype=dtype).copy()
    return array.reshape(shape[::-1]).T if fortran else array.reshape(shape)


def _reason(exc: BaseException) -> str:
    """First line of an exception's message (or its type)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _describe(array: np.ndarray) -> str:
    """A short description of an array for error messages."""
    return f"{array.dtype} array of shape {array.shape}"


def validate_log(log: dict) -> int:
    """Check a log's known keys (see :data:`LOG_FIELDS`, :func:`multibody_fields`); return N.

    Checks, each failure one :class:`LogFormatError` naming the key: ``t`` present, (N,) with
    N <= :data:`MAX_LOG_TICKS` (0 for a run that fell at once; the viewer needs N >= 1), finite and strictly increasing in steps of at most
    :data:`MAX_LOG_STEP`; every known per-tick key numeric (integers for the integer fields),
    of shape (N, ...) with its documented trailing shape, and finite (NaN allowed where it
    means "no plan", :data:`NAN_MEANS_NONE`); ``robot`` a 0-d string.
    Keys the table does not know pass unchecked.
    """
    if "t" not in log:
        raise LogFormatError("log['t']", None, "required key is missing (a log written by "
                             "`bid-wbc run` has it)")
    t = np.asarray(log["t"])
    if t.ndim != 1 or len(t) > MAX_LOG_TICKS:
        raise LogFormatError("log['t'].shape", t.shape, f"shape (N,) with N <= {MAX_LOG_TICKS:,}")
    n_ticks = len(t)
    for name, (trailing, dtype, _) in all_fields().items():
        if name in log:
            _check_field(name, np.asarray(log[name]), n_ticks, trailing, dtype)
    steps = np.diff(t.astype(float))
    if len(steps) and not (steps.min() > 0 and steps.max() <= MAX_LOG_STEP * (1 + 1e-9)):
        k = int(np.argmax((steps <= 0) | (steps > MAX_LOG_STEP * (1 + 1e-9))))
        raise LogFormatError("log['t']", f"t[{k}] = {t[k]:g}, t[{k + 1}] = {t[k + 1]:g}",
                             f"times must increase in steps of at most {MAX_LOG_STEP:g} s")
    if "robot" in log:
        value = np.asarray(log["robot"])
        if value.shape != () or value.dtype.kind not in "US":
            raise LogFormatError("log['robot']", _describe(value),
                                 "a 0-d string array (the robot's name or path)")
    return n_ticks


def _check_field(name: str, array: np.ndarray, n_ticks: int, trailing: tuple, dtype) -> None:
    """dtype, shape (N,) + trailing (``None``: any length) and finite values of one key."""
    integer = np.issubdtype(np.dtype(dtype), np.integer)
    kinds = "biu" if integer else "biuf"
    if array.dtype.kind not in kinds:
        raise LogFormatError(f"log[{name!r}].dtype", str(array.dtype),
                             "integers" if integer else "numbers")
    shape = array.shape
    if shape[:1] != (n_ticks,) or len(shape) != 1 + len(trailing) or \
            any(e is not None and s != e for s, e in zip(shape[1:], trailing)):
        want = ", ".join(["N"] + ["*" if e is None else str(e) for e in trailing])
        raise LogFormatError(f"log[{name!r}].shape", shape, f"shape ({want}) with N = {n_ticks} "
                             "(the length of log['t'])")
    bad = None
    if array.dtype.kind == "f":
        bad = np.isinf(array) if name in NAN_MEANS_NONE else ~np.isfinite(array)
    if bad is not None and bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise LogFormatError(f"log[{name!r}]", f"{array[index]} at index {index}",
                             "finite values at every tick")
