"""The compiled whole-body control tick: Pinocchio, tasks, QP assembly, ProxQP and the torque
recovery of :class:`~bid_wbc.wbc.multibody.MultibodyController` in C++ (``bid_wbc/wbc/_tick``,
built through nanobind by ``pip install``).

The Python path (:mod:`.state`, :mod:`.tasks`, :mod:`.contacts`, :mod:`.qp`, :mod:`.solver`) is
the reference: the compiled tick mirrors it operation for operation and runs the same ProxQP
(its headers, compiled for generic x86-64 without AVX, like the portable build the Python path
loads).  Pinocchio's outputs are the Python path's to the bit; the products of the tasks and the
assembly sum in Eigen's order instead of OpenBLAS's, so the torques and contact forces agree
with the Python path's to rounding (``tests/test_compiled_tick.py`` bounds the difference on
the recorded ticks of four multibody runs), not to the bit.  A run with the compiled tick is
bit-identical from process to process: every array that is reduced is owned (and aligned) by
the extension.

``[wbc] compiled = true | false`` selects it (default false: the Python path).
When it is not (not built, or built against another Pinocchio or ProxSuite), the Python path
runs and one line on stderr says so, once per process.

:class:`CompiledState` stands in for the controller's :class:`~bid_wbc.wbc.state.WbcState`: the
loop's estimator reads the CoM and the feet from the extension; anything else (a task's or a
contact's ``compute`` called from outside) is answered by a Python :class:`WbcState` updated
lazily for the same ``q``, ``v``.
"""
from __future__ import annotations

import math
import sys
from importlib import metadata
from typing import NamedTuple

import numpy as np

from ..errors import BidError

_tick = None
_REASON: str | None = None
try:  # Pinocchio first: its bindings load the shared libraries the extension links to
    import pinocchio as _pin

    from . import proxsuite_build as _proxsuite_build  # noqa: F401  (the portable ProxQP first)
    from . import _tick
except Exception as exc:  # noqa: BLE001 - any failure means: no compiled tick
    _tick = None
    _REASON = f"{type(exc).__name__}: {exc}".splitlines()[0]
else:
    _versions = {"pin": (_tick.PINOCCHIO_VERSION, _pin.__version__),
                 "proxsuite": (_tick.PROXSUITE_VERSION, metadata.version("proxsuite"))}
    for _name, (_built, _installed) in _versions.items():
        if _built != _installed:
            _REASON = f"built against {_name} {_built}, {_installed} is installed"
            _tick = None
            break

AVAILABLE: bool = _tick is not None
"""Whether the compiled tick can run in this process."""

_noted = False


def unavailable_reason() -> str | None:
    """Why the compiled tick is not available (None when it is)."""
    return _REASON


def note_unavailable() -> None:
    """Say once per process, on stderr, that the Python path runs instead."""
    global _noted
    if not _noted:
        _noted = True
        print(f"bid-wbc: the compiled whole-body tick is not available ({_REASON}); "
              "using the Python path (reinstall with pip install -e . to build it)",
              file=sys.stderr)


def use_compiled(setting: bool | None) -> bool:
    """Whether a controller with ``[wbc] compiled = setting`` (default false) runs the
    compiled tick; one line on stderr when it would and cannot."""
    if not setting:
        return False
    if not AVAILABLE:
        note_unavailable()
        return False
    return True


GROUPS = {}
"""Active-group bits of the extension -> the names of :mod:`.contacts` (filled below)."""
if AVAILABLE:
    GROUPS = {_tick.FORCE_LIMIT: "force_limit", _tick.FRICTION: "friction",
              _tick.TORQUE_LIMIT: "torque_limit"}
_ACTIVE: dict[int, frozenset] = {0: frozenset()}


def active_names(bits: int) -> frozenset:
    """The binding inequality groups of a bit set, as :meth:`QpSolver.active_groups` names them."""
    names = _ACTIVE.get(bits)
    if names is None:
        names = _ACTIVE[bits] = frozenset(name for bit, name in GROUPS.items() if bits & bit)
    return names


class CompiledState:
    """The state of a compiled controller (the interface of :class:`WbcState` the loop uses).

    :meth:`update` runs Pinocchio in the extension; ``com``, ``com_velocity``,
    ``frame_position``, ``frame_rotation`` and ``frame_velocity`` read from it.  Every other
    attribute is the Python :class:`WbcState`'s, updated on first use after each
    :meth:`update` (the same ``q``, ``v``; its Pinocchio outputs are the extension's)."""

    def __init__(self, tick, reference, frames: dict[str, tuple[int, bool]], buffer: np.ndarray):
        self._tick = tick
        self._reference = reference
        self._frames = frames  # name -> (index in the extension, spatial)
        self._buffer = buffer  # written by the extension's update: com, com velocity, frames
        self._positions = {name: slice(6 + 12 * i, 9 + 12 * i) for name, (i, _) in frames.items()}
        self._rotations = {name: slice(9 + 12 * i, 18 + 12 * i)
                           for name, (i, spatial) in frames.items() if spatial}
        self.robot = reference.robot
        self.model = reference.model
        self._gathers: dict[tuple[str, ...], np.ndarray] = {}  # see frame_positions
        self._fresh = True
        self.updated = False

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Run Pinocchio (in the extension) for the tick's ``q`` and ``v``."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.ndim != 1 or v.ndim != 1 or not self._tick.update_bound(q, v):
            model = self.model
            if q.shape != (model.nq,) or v.shape != (model.nv,):
                raise BidError(f"state: q has shape {q.shape}, v {v.shape}; robot "
                               f"{self.robot.name!r} needs ({model.nq},) and ({model.nv},)")
            raise BidError(f"state: q = {q}, v = {v} are not finite")
        self._fresh = False
        self.updated = True

    @property
    def q(self) -> np.ndarray:
        """Configuration of the tick (a copy)."""
        return self._tick.q()

    @property
    def v(self) -> np.ndarray:
        """Velocity of the tick (a copy)."""
        return self._tick.v()

    def reference(self):
        """The Python :class:`WbcState`, updated for the last :meth:`update`."""
        if not self._fresh:
            self._reference.update(self._tick.q(), self._tick.v())
            self._fresh = True
        return self._reference

    @property
    def com(self) -> np.ndarray:
        """CoM position [m] (a copy)."""
        return self._buffer[0:3].copy()

    @property
    def com_velocity(self) -> np.ndarray:
        """CoM velocity [m/s] (a copy)."""
        return self._buffer[3:6].copy()

    def frame_position(self, name: str) -> np.ndarray:
        """World position of a registered frame [m] (a copy)."""
        rows = self._positions.get(name)
        if rows is None:
            return self.reference().frame_position(name)
        return self._buffer[rows].copy()

    def frame_positions(self, names: tuple[str, ...]) -> np.ndarray:
        """(len(names), 3) world positions of registered frames [m] (a copy, one gather)."""
        index = self._gathers.get(names)
        if index is None:
            rows = [self._positions.get(name) for name in names]
            if None in rows:
                return np.array([self.frame_position(name) for name in names])
            index = self._gathers[names] = np.array([range(r.start, r.stop) for r in rows])
        return self._buffer.take(index)

    def frame_rotation(self, name: str) -> np.ndarray:
        """(3, 3) world rotation of a spatial frame (a copy)."""
        rows = self._rotations.get(name)
        if rows is None:
            return self.reference().frame_rotation(name)
        return self._buffer[rows].reshape(3, 3).copy()

    def frame_velocity(self, name: str) -> np.ndarray:
        """World linear velocity of a frame registered with derivatives or spatial [m/s]."""
        return self.reference().frame_velocity(name)

    def __getattr__(self, name: str):
        if name.startswith("__") or name in ("_reference", "_fresh", "_tick", "_frames",
                                             "_buffer", "_positions", "_rotations", "_gathers"):
            raise AttributeError(name)
        return getattr(self.reference(), name)


class _Results:
    """``results.x`` of the last compiled solve (what tests read from a ProxQP solver)."""

    def __init__(self, tick):
        self._tick = tick

    @property
    def x(self) -> np.ndarray:
        return self._tick.last_x()


class _Solver:
    def __init__(self, tick):
        self.results = _Results(tick)


class CompiledSolverView:
    """What :class:`~bid_wbc.wbc.solver.QpSolver` exposes for inspection, for the compiled
    tick: ``n_init``, ``n_timeouts`` and ``_solvers[key].results.x`` (the last solve's)."""

    def __init__(self, tick):
        self._tick = tick
        self._solvers = _LastSolve(tick)

    @property
    def n_init(self) -> int:
        return self._tick.n_init

    @property
    def n_timeouts(self) -> int:
        return self._tick.n_timeouts


class _LastSolve(dict):
    def __init__(self, tick):
        super().__init__()
        self._solver = _Solver(tick)

    def __getitem__(self, key):
        return self._solver

    def get(self, key, default=None):
        return self._solver


def build_tick(controller):
    """The extension's ``Tick`` for a :class:`MultibodyController` (its robot, model, settings,
    tasks and contacts as built in Python), and the frames' index map for
    :class:`CompiledState`."""
    state = controller.state
    s = controller.settings
    frames: list[tuple[int, bool, bool]] = []
    index: dict[str, tuple[int, bool]] = {}
    for name, frame_id in state._frames.items():
        index[name] = (len(frames), False)
        frames.append((int(frame_id), False, name in state._derivatives))
    for name, frame_id in state._spatial.items():
        index[name] = (len(frames), True)
        frames.append((int(frame_id), True, False))
    feet = []
    for foot in controller.feet:
        offsets = [] if foot.offsets is None else [float(x) for x in foot.offsets.ravel()]
        points = [] if foot.offsets is not None else [index[p][0] for p in foot.points]
        feet.append((foot.n_points, foot.spatial, index[foot.frame][0], points, offsets,
                     foot.max_force, foot.damping))
    mus = {foot.mu for foot in controller.feet}
    if len(mus) != 1:
        raise BidError("compiled tick: the feet have different friction coefficients")
    from .settings import WEIGHTS

    weights = [[controller._phase_weights(phase)[key] for key in WEIGHTS]
               for phase in ("stance", "flight")]
    yaw = controller.torso.yaw_gains
    gains = [s.swing_kp, s.swing_kd, s.posture_kp, s.posture_kd, s.torso_kp, s.torso_kd,
             yaw[0] if yaw else math.nan, yaw[1] if yaw else math.nan,
             s.angular_momentum_kp, s.angular_momentum_kd, s.contact_ramp_time,
             math.inf if s.angular_momentum_error_max is None else s.angular_momentum_error_max]
    reg = controller.regularisation.weights
    posture = controller.posture
    tick = _tick.Tick(
        controller.model.saveToString(), float(controller.robot.mass), int(controller.robot.root_nv),
        frames, index[controller.torso_frame][0],
        [index[frame][0] for frame in controller.foot_frames], feet, mus.pop(),
        np.asarray(controller.robot.torque_limits, dtype=float), posture.q_ref.astype(float),
        [int(r) for r in posture.leg_rows], *weights, [float(g) for g in gains],
        [float(r) for r in reg], [float(x) for x in controller._scales], float(s.eps_abs),
        int(s.max_iter), 0.0 if s.time_limit is None else float(s.time_limit))
    n_out = controller.robot.n_actuated + 6 + controller.model.nv
    buffers = CompiledBuffers(np.zeros(INPUTS), np.zeros(n_out), np.zeros(6 + 12 * len(frames)))
    tick.bind(buffers.input, buffers.output, buffers.state)
    return tick, index, buffers


INPUTS = 26
"""Size of the command buffer of the extension's ``Tick.solve`` (f_com_des, contact_age,
heading, yaw_rate, swing_heading, the two swing references)."""


class CompiledBuffers(NamedTuple):
    """Arrays the extension reads the command from and writes its results to (bound once)."""

    input: np.ndarray
    output: np.ndarray
    state: np.ndarray
