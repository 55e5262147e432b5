"""One Pinocchio evaluation per control tick; tasks and contacts read from it, never recompute.

:meth:`WbcState.update` runs, once per tick,

* ``crba`` -> mass matrix M(q) (symmetrised),
* ``nonLinearEffects`` -> h(q, v) = C(q, v) v + g(q) [N, N m],
* ``computeCentroidalMapTimeVariation`` -> centroidal map A_g(q) and its time variation
  dA_g(q, v) (rows: linear [N s], angular [N m s]), and the CoM position,
* for the registered frames only: ``computeJointJacobians``, ``updateFramePlacements`` -> frame
  position and LOCAL_WORLD_ALIGNED Jacobian; for frames registered with ``derivatives=True``
  also ``forwardKinematics(q, v, 0)`` -> frame velocity and the classical-acceleration drift
  Jdot v (the frame acceleration at v_dot = 0); for frames registered with ``spatial=True``
  the same in 6D (linear rows first) and the frame's rotation.
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import BidError
from ..robot import RobotModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class WbcState:
    """Kinematic and dynamic quantities of one tick, computed by :meth:`update`.

    Attributes (valid after :meth:`update`):
        q, v: configuration and velocity of the tick.
        mass_matrix: (nv, nv) M [kg, kg m^2].
        nonlinear: (nv,) h = C v + g [N, N m].
        centroidal_map: (6, nv) A_g, momentum h_g = A_g v (linear rows first).
        centroidal_drift: (6,) dA_g v, so that d/dt h_g = A_g v_dot + dA_g v [N, N m].
    """

    def __init__(self, robot: RobotModel, model: pin.Model | None = None):
        """``model`` defaults to ``robot.model`` (pass a copy to change e.g. its gravity)."""
        self.robot = robot
        self.model = robot.model if model is None else model
        self.data = self.model.createData()
        nv = self.model.nv
        self.q = pin.neutral(self.model)
        self.v = np.zeros(nv)
        self.mass_matrix = np.zeros((nv, nv))
        self.nonlinear = np.zeros(nv)
        self.centroidal_map = np.zeros((6, nv))
        self.centroidal_drift = np.zeros(6)
        self._zero_acc = np.zeros(nv)
        self._frames: dict[str, int] = {}
        self._jacobian: dict[str, np.ndarray] = {}
        self._position: dict[str, np.ndarray] = {}
        self._velocity: dict[str, np.ndarray] = {}
        self._drift: dict[str, np.ndarray] = {}
        # strictly lower triangle: crba fills the upper one, the lower is its transpose
        self._lower = np.tril(np.ones((nv, nv), dtype=bool), -1)
        self._derivatives: set[str] = set()
        self._spatial: dict[str, int] = {}
        self._jacobian6: dict[str, np.ndarray] = {}
        self._twist: dict[str, np.ndarray] = {}
        self._drift6: dict[str, np.ndarray] = {}
        self._rotation: dict[str, np.ndarray] = {}
        self._square, self._wide = (nv, nv), (6, nv)
        self.updated = False

    def register_frame(self, name: str, derivatives: bool = False, spatial: bool = False) -> None:
        """Ask for the position and Jacobian of frame ``name`` at every :meth:`update`, and for
        its velocity and drift Jdot v too when ``derivatives`` is True; ``spatial`` adds the 6D
        Jacobian, twist and drift (linear rows first, LOCAL_WORLD_ALIGNED) and the rotation."""
        if spatial and name not in self._spatial:
            self._spatial[name] = self.robot.frame_id(name)
            self._jacobian6[name] = np.zeros((6, self.model.nv))
            self._twist[name] = np.zeros(6)
            self._drift6[name] = np.zeros(6)
            self._rotation[name] = np.eye(3)
            self._frames.pop(name, None)
            self._derivatives.discard(name)
            # the linear quantities are views of the 6D ones (linear rows first)
            self._jacobian[name] = self._jacobian6[name][:3]
            self._velocity[name] = self._twist[name][:3]
            self._drift[name] = self._drift6[name][:3]
            self._position[name] = np.zeros(3)
            return
        if name in self._spatial:
            return
        if name not in self._frames:
            self._frames[name] = self.robot.frame_id(name)
            self._jacobian[name] = np.zeros((3, self.model.nv))
            self._position[name] = np.zeros(3)
            self._velocity[name] = np.zeros(3)
            self._drift[name] = np.zeros(3)
        if derivatives:
            self._derivatives.add(name)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Run Pinocchio once for the tick's ``q`` and ``v`` (see the module docstring)."""
        model, data = self.model, self.data
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.shape != (model.nq,) or v.shape != (model.nv,):
            raise BidError(f"state: q has shape {q.shape}, v {v.shape}; robot "
                           f"{self.robot.name!r} needs ({model.nq},) and ({model.nv},)")
        if not math.isfinite(q @ q + v @ v):  # NaN and inf propagate into the sum
            raise BidError(f"state: q = {q}, v = {v} are not finite")
        self.q[:] = q
        self.v[:] = v
        mass = pin.crba(model, data, q).reshape(self._square)  # eigenpy squeezes nv = 1
        self.mass_matrix[:] = mass
        if model.nv > 1:  # crba fills the upper triangle
            np.copyto(self.mass_matrix, mass.T, where=self._lower)
        self.nonlinear[:] = pin.nonLinearEffects(model, data, q, v)
        pin.computeCentroidalMapTimeVariation(model, data, q, v)
        self.centroidal_map[:] = data.Ag.reshape(self._wide)
        np.dot(data.dAg.reshape(self._wide), v, out=self.centroidal_drift)
        if self._frames or self._spatial:
            if self._derivatives or self._spatial:
                pin.forwardKinematics(model, data, q, v, self._zero_acc)
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            for name, frame_id in self._frames.items():
                jacobian = pin.getFrameJacobian(model, data, frame_id, _LWA)
                self._jacobian[name][:] = jacobian.reshape(self._wide)[:3]
                self._position[name][:] = data.oMf[frame_id].translation
                if name in self._derivatives:
                    self._velocity[name][:] = pin.getFrameVelocity(model, data, frame_id,
                                                                   _LWA).linear
                    self._drift[name][:] = pin.getFrameClassicalAcceleration(
                        model, data, frame_id, _LWA).linear
            for name, frame_id in self._spatial.items():
                self._jacobian6[name][:] = pin.getFrameJacobian(model, data, frame_id,
                                                                _LWA).reshape(self._wide)
                self._twist[name][:] = pin.getFrameVelocity(model, data, frame_id, _LWA).vector
                self._drift6[name][:] = pin.getFrameClassicalAcceleration(model, data, frame_id,
                                                                          _LWA).vector
                placement = data.oMf[frame_id]
                self._rotation[name][:] = placement.rotation
                self._position[name][:] = placement.translation
        self.updated = True

    @property
    def com(self) -> np.ndarray:
        """CoM position [m] (computed by the centroidal map of :meth:`update`)."""
        return np.array(self.data.com[0])

    # ------------------------------------------------------------------ frame access
    def frame_position(self, name: str) -> np.ndarray:
        """World position of a registered frame [m]."""
        return self._position[name]

    def frame_positions(self, names: tuple[str, ...]) -> np.ndarray:
        """(len(names), 3) world positions of registered frames [m] (a new array)."""
        return np.array([self._position[name] for name in names])

    def frame_jacobian(self, name: str) -> np.ndarray:
        """(3, nv) translational Jacobian of a registered frame, LOCAL_WORLD_ALIGNED."""
        return self._jacobian[name]

    def frame_velocity(self, name: str) -> np.ndarray:
        """World linear velocity of a frame registered with ``derivatives=True`` [m/s]."""
        return self._velocity[name]

    def frame_jacobian6(self, name: str) -> np.ndarray:
        """(6, nv) Jacobian of a frame registered with ``spatial=True`` (linear rows first,
        LOCAL_WORLD_ALIGNED)."""
        return self._jacobian6[name]

    def frame_twist(self, name: str) -> np.ndarray:
        """(6,) linear [m/s] and angular [rad/s] world-aligned velocity of a spatial frame."""
        return self._twist[name]

    def frame_drift6(self, name: str) -> np.ndarray:
        """(6,) classical acceleration of a spatial frame at v_dot = 0 [m/s^2, rad/s^2]."""
        return self._drift6[name]

    def frame_rotation(self, name: str) -> np.ndarray:
        """(3, 3) world rotation of a spatial frame."""
        return self._rotation[name]

    @property
    def com_velocity(self) -> np.ndarray:
        """CoM velocity [m/s] (the centroidal map's linear rows times v, over the mass)."""
        return self.centroidal_map[:3] @ self.v / self.robot.mass

    def frame_drift(self, name: str) -> np.ndarray:
        """Classical acceleration at v_dot = 0, i.e. Jdot v [m/s^2], of a frame registered with
        ``derivatives=True``."""
        return self._drift[name]
