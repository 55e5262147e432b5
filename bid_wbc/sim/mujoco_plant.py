"""A multibody robot simulated by MuJoCo, behind the :class:`~bid_wbc.sim.plant.Plant` interface.

The model is :func:`~bid_wbc.sim.mujoco_model.build_mujoco_model` of the same URDF and
``robot.toml`` the controller loads into Pinocchio.  Each control period ``dt`` the plant holds
the joint torques (clipped to the torque limits) and the external force on the base constant for
``round(dt / timestep)`` MuJoCo steps.

Sensors (:meth:`MujocoPlant.measure`): ``q``, ``v`` in Pinocchio's convention; per foot, whether
any of its geoms touched the floor in the last MuJoCo step, and the total ground force on it
(world frame [N], the force ON the foot), averaged over the steps of the last period (so
``foot_force * dt`` is the period's ground impulse).

With ``floor_height`` and ``floor_step`` (the floor-change fault, ``Faults``) the model has the
changed ground too and :class:`~bid_wbc.sim.mujoco_floor.FloorChange` moves the feet onto it
from the ``floor_step``-th touch-down on (``plant.floor``; None without the fault).
"""
from __future__ import annotations


import mujoco
import numpy as np

from ..errors import ConfigError
from ..floats import clip as _clip, new_named_tuple as _new
from ..robot import RobotModel
from .mujoco_model import StateMap, build_mujoco_model
from .plant import Measurement, tilt_fall

_BAD_QACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
_last_warning: list[str] = []


def _keep_warning(message: str) -> None:
    """MuJoCo's warnings go here instead of into a MUJOCO_LOG.TXT in the working directory."""
    _last_warning[:] = [message.strip()]


if mujoco.get_mju_user_warning() is None:
    mujoco.set_mju_user_warning(_keep_warning)


def scale_masses(model: mujoco.MjModel, data: mujoco.MjData, factor: float) -> None:
    """Multiply every body's mass [kg] and rotational inertia [kg m^2] by ``factor`` (> 0) and
    recompute the model's derived constants (subtree masses, ...)."""
    if not (np.isfinite(factor) and factor > 0):
        raise ConfigError("mass_scale", factor, "a finite factor > 0")
    model.body_mass[:] *= factor
    model.body_inertia[:] *= factor
    mujoco.mj_setConst(model, data)


class MujocoPlant:
    """MuJoCo simulation of ``robot`` stepped once per control period ``dt`` [s].

    Args:
        robot: the loaded robot (``root_joint`` "free_flyer" or "fixed").
        dt: control period [s], a whole multiple of ``robot.mujoco.timestep``.
        q0: (nq,) initial Pinocchio configuration.
        v0: (nv,) initial Pinocchio velocity (default zero).
        mass_scale: every body's mass and rotational inertia is the URDF's times this factor
            (> 0; a mass error of the plant: the CoM of each body stays where it is).
        terrain: the scenario's :class:`bid_wbc.terrain.Terrain` (None: the flat floor at 0).
        floor_height, floor_step: the floor change [m] from this touch-down on
            (:mod:`bid_wbc.sim.mujoco_floor`; 0: none).

    Attributes:
        dt: control period [s].
        model, data: the ``mujoco.MjModel`` / ``mujoco.MjData``.
        substeps: MuJoCo steps per control period.
        state_map: the :class:`~bid_wbc.sim.mujoco_model.StateMap` (q, v) <-> (qpos, qvel).
        floor: the :class:`~bid_wbc.sim.mujoco_floor.FloorChange` (None without one).
    """

    def __init__(self, robot: RobotModel, dt: float, q0: np.ndarray, v0: np.ndarray | None = None,
                 mass_scale: float = 1.0, terrain=None, floor_height: float = 0.0,
                 floor_step: int = 0):
        self.robot = robot
        self.dt = float(dt)
        change = floor_step >= 1 and floor_height != 0.0
        self.model, self.substeps = build_mujoco_model(robot, dt, terrain,
                                                       floor_height if change else None)
        self.data = mujoco.MjData(self.model)
        if mass_scale != 1.0:
            scale_masses(self.model, self.data, mass_scale)
        self.diverged: str | None = None  # why MuJoCo's integration failed, once it has
        self.state_map = StateMap(robot, self.model)
        model = self.model
        self._root_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.root_link)
        # geom -> foot index (0 left, 1 right) or -1
        self._geom_foot = np.full(model.ngeom, -1, dtype=np.intp)
        self._foot_bodies = np.zeros(2, dtype=np.intp)
        for leg, link in enumerate(robot.foot_links):
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)
            self._foot_bodies[leg] = body
            self._geom_foot[(model.geom_bodyid == body) & (model.geom_contype != 0)] = leg
        low, high = model.actuator_ctrlrange[:, 0].copy(), model.actuator_ctrlrange[:, 1].copy()
        unlimited = model.actuator_ctrllimited == 0
        low[unlimited], high[unlimited] = -np.inf, np.inf
        self._ctrl_low, self._ctrl_high = low, high
        # cached views into MjData (valid for the lifetime of self.data)
        self._qpos, self._qvel, self._ctrl = self.data.qpos, self.data.qvel, self.data.ctrl
        self._xfrc = self.data.xfrc_applied[self._root_body]
        self._cfrc_ext = self.data.cfrc_ext
        self._warning = self.data.warning[_BAD_QACC]  # a live view of MjData's counter
        self._contact = np.zeros(2, dtype=bool)
        self._force = np.zeros((2, 3))
        self._force_sum = np.zeros((2, 3))
        self.applied_command = np.zeros(model.nu)  # the torques of the last step [N m]
        self.floor = None
        if change:
            from ..terrain import flat
            from .ground import PlantGround
            from .mujoco_floor import FloorChange

            ground = PlantGround(terrain if terrain is not None else flat(0.0), floor_height,
                                 floor_step)
            self.floor = FloorChange(model, [np.flatnonzero(self._geom_foot == leg)
                                             for leg in (0, 1)], ground)
        self.reset(q0, v0)

    # ------------------------------------------------------------------ Plant protocol
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.data.time

    def reset(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Put the robot at ``(q, v)`` (Pinocchio convention), zero torques and forces, time 0."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.nq,):
            raise ConfigError("q0", q.shape, f"must have nq = {self.robot.nq} entries")
        v = np.zeros(self.robot.nv) if v is None else np.asarray(v, dtype=float)
        if v.shape != (self.robot.nv,):
            raise ConfigError("v0", v.shape, f"must have nv = {self.robot.nv} entries")
        mujoco.mj_resetData(self.model, self.data)
        self.state_map.to_mujoco(q, v, self._qpos, self._qvel)
        mujoco.mj_forward(self.model, self.data)
        self._force_sum[:] = 0.0
        self._contact[:] = False
        self._accumulate_contacts()
        self._force[:] = self._force_sum
        if self.floor is not None:
            self.floor.reset(self._contact, self.data.time)

    def measure(self) -> Measurement:
        """q, v (Pinocchio), foot contact flags and ground forces on the feet (world, [N])."""
        q, v = self.state_map.to_pinocchio(self._qpos, self._qvel)
        # Measurement(q, v, ...) without the NamedTuple's Python-level __new__ (once a tick)
        return _new(Measurement, (q, v, self._contact.copy(), self._force.copy(), None))

    def step(self, command: np.ndarray, f_ext: np.ndarray) -> None:
        """Hold joint torques ``command`` [N m] (Pinocchio's actuated-joint order, clipped to the
        limits) and the world force ``f_ext`` (3,) [N] on the base for one control period."""
        self.applied_command = command
        _clip(command, self._ctrl_low, self._ctrl_high, out=self._ctrl)
        self._xfrc[0:3] = f_ext
        self._force_sum[:] = 0.0
        warning = self._warning
        bad = warning.number
        model, data, accumulate, contact = self.model, self.data, self._accumulate_contacts, \
            self._contact
        for _ in range(self.substeps):
            mujoco.mj_step(model, data)
            contact[:] = False
            accumulate()
        np.multiply(self._force_sum, 1.0 / self.substeps, out=self._force)
        if self.floor is not None:
            self.floor.update(self.data, self._contact)
        if warning.number != bad and self.diverged is None:
            # MuJoCo resets the state after a non-finite acceleration: that is no motion
            self.diverged = (f"MuJoCo's integration diverged at t = {self.data.time:.3f} s "
                             f"({_last_warning[0] if _last_warning else 'bad acceleration'})")

    def applied_force(self, measurement: Measurement) -> np.ndarray:
        """Ground force that acted on the robot during the last step (MuJoCo's contacts) [N]."""
        # foot_force.sum(axis=0) of the two feet's rows: one addition per entry
        (ax, ay, az), (bx, by, bz) = measurement.foot_force.tolist()
        return np.array((ax + bx, ay + by, az + bz))

    def fell(self, measurement: Measurement) -> str | None:
        """A simulation that diverged has fallen; so has a floating base (the torso) tilted
        more than 60 degrees from upright."""
        if self.diverged is not None:
            return self.diverged
        if self.robot.root_joint != "free_flyer":
            return None
        return tilt_fall(measurement.q)

    # ------------------------------------------------------------------ contacts
    def _accumulate_contacts(self) -> None:
        """Add the ground force on each foot of the contacts in ``data`` to ``_force_sum`` and
        set the contact flags (contacts and forces of the last step's pre-integration state).

        The force is MuJoCo's external force on the foot bodies (``cfrc_ext`` of
        ``mj_rnePostConstraint``: the sum of the contact forces on the body, world frame); only
        the feet touch the floor and nothing else, so that is the ground force on the foot.
        """
        data = self.data
        if data.ncon == 0:
            return
        left = right = False
        for a, b in self._geom_foot[data.contact.geom].tolist():  # one geom is the floor (-1)
            leg = a if a > b else b  # max(a, b)
            if leg == 0:
                left = True
            elif leg == 1:
                right = True
        contact = self._contact
        if left:
            contact[0] = True
        if right:
            contact[1] = True
        mujoco.mj_rnePostConstraint(self.model, data)
        self._force_sum += self._cfrc_ext[self._foot_bodies, 3:6]
