"""A multibody robot simulated by Drake, behind the :class:`~bid_wbc.sim.plant.Plant` interface.

The model is :func:`~bid_wbc.sim.drake_model.add_robot` of the same URDF and ``robot.toml`` the
controller loads into Pinocchio (a discrete ``MultibodyPlant``, point contact at the sole
spheres: the module docstring there says why).  Needs the ``drake`` extra
(``pip install -e '.[drake]'``).

Each control period ``dt`` the plant holds the joint torques (clipped to the torque limits) and
the external force on the base (at the base body's centre of mass, as MuJoCo's
``xfrc_applied``) constant for ``round(dt / timestep)`` Drake steps (``Simulator.AdvanceTo``).

Sensors (:meth:`DrakePlant.measure`): ``q``, ``v`` in Pinocchio's convention
(:class:`~bid_wbc.sim.drake_model.DrakeStateMap`); per foot, whether any of its spheres touched
the ground in the last Drake step, and the total ground force on it (world frame [N], the force
ON the foot), averaged over the steps of the last period (so ``foot_force * dt`` is the period's
ground impulse).  Drake's output ports are sampled (the plant's default): after a step the
contact results are those of that step, so the flags and forces mean what MuJoCo's do.  The fall
rule is MuJoCo's: a failed step, or the torso tilted more than 60 degrees.
"""
from __future__ import annotations


import numpy as np

from ..errors import ConfigError
from ..robot import RobotModel
from .drake_model import add_robot, foot_contacts, require_drake, substeps_per_period
from .plant import Measurement, tilt_fall



class DrakePlant:
    """Drake simulation of ``robot`` stepped once per control period ``dt`` [s].

    Args:
        robot: the loaded robot (``root_joint`` "free_flyer" or "fixed").
        dt: control period [s], a whole multiple of ``robot.drake.timestep``.
        q0: (nq,) initial Pinocchio configuration.
        v0: (nv,) initial Pinocchio velocity (default zero).
        mass_scale: every body's mass and rotational inertia is the URDF's times this factor.
        terrain: a :class:`bid_wbc.terrain.Terrain` (None or flat: the floor at z = 0).

    Attributes:
        dt: control period [s].
        diagram, simulator, plant, plant_context: Drake's objects.
        substeps: Drake steps per control period.
        state_map: the :class:`DrakeStateMap`.
        applied_command: the torques of the last step [N m].
    """

    def __init__(self, robot: RobotModel, dt: float, q0: np.ndarray,
                 v0: np.ndarray | None = None, mass_scale: float = 1.0, terrain=None):
        require_drake()
        from pydrake.multibody.math import SpatialForce
        from pydrake.multibody.plant import ExternallyAppliedSpatialForce
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder

        self.robot = robot
        self.dt = float(dt)
        self.substeps = substeps_per_period(robot, dt)
        self.timestep = robot.drake.timestep
        builder = DiagramBuilder()
        handles = add_robot(builder, robot, terrain)
        self.handles = handles
        self.plant, self.state_map = handles.plant, handles.state_map
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        context = self.simulator.get_mutable_context()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(context)
        if mass_scale != 1.0:
            scale_masses(self.plant, self.plant_context, mass_scale)
        plant = self.plant
        self._foot_indices = tuple(int(body.index()) for body in handles.foot_bodies)
        self._low = -np.asarray(robot.torque_limits, dtype=float)
        self._high = np.asarray(robot.torque_limits, dtype=float)
        self._actuation = plant.get_actuation_input_port().FixValue(
            self.plant_context, np.zeros(plant.num_actuators()))
        self._push = ExternallyAppliedSpatialForce()
        self._push.body_index = handles.base.index()
        self._push.p_BoBq_B = handles.base.CalcCenterOfMassInBodyFrame(self.plant_context)
        self._push.F_Bq_W = SpatialForce(np.zeros(3), np.zeros(3))
        self._push_port = plant.get_applied_spatial_force_input_port()
        self._push_port.FixValue(self.plant_context, [self._push])
        self._f_ext = np.zeros(3)
        self._contact_port = plant.get_contact_results_output_port()
        self._contact = np.zeros(2, dtype=bool)
        self._force = np.zeros((2, 3))
        self._steps = 0
        self.diverged: str | None = None
        self.applied_command = np.zeros(robot.n_actuated)
        self._SpatialForce = SpatialForce
        self.reset(q0, v0)

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._steps * self.timestep

    def reset(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Put the robot at ``(q, v)`` (Pinocchio convention), zero torques and forces, time 0."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.nq,):
            raise ConfigError("q0", q.shape, f"must have nq = {self.robot.nq} entries")
        v = np.zeros(self.robot.nv) if v is None else np.asarray(v, dtype=float)
        if v.shape != (self.robot.nv,):
            raise ConfigError("v0", v.shape, f"must have nv = {self.robot.nv} entries")
        context = self.simulator.get_mutable_context()
        context.SetTime(0.0)
        self.plant.SetPositionsAndVelocities(self.plant_context, self.state_map.to_drake(q, v))
        self._actuation.GetMutableData().get_mutable_value().SetFromVector(
            np.zeros(self.plant.num_actuators()))
        self._set_push(np.zeros(3))
        self._steps = 0
        self.diverged = None
        self.simulator.Initialize()
        self._contact[:] = False
        self._force[:] = 0.0

    def measure(self) -> Measurement:
        """q, v (Pinocchio), foot contact flags and ground forces on the feet (world, [N])."""
        x = self.plant.GetPositionsAndVelocities(self.plant_context)
        q, v = self.state_map.to_pinocchio(x)
        return Measurement(q, v, self._contact.copy(), self._force.copy())

    def _set_push(self, f_ext: np.ndarray) -> None:
        self._f_ext = np.array(f_ext, dtype=float)
        self._push.F_Bq_W = self._SpatialForce(np.zeros(3), self._f_ext)
        self._push_port.FixValue(self.plant_context, [self._push])

    def step(self, command: np.ndarray, f_ext: np.ndarray) -> None:
        """Hold joint torques ``command`` [N m] (Pinocchio's actuated-joint order, clipped to the
        limits) and the world force ``f_ext`` (3,) [N] on the base for one control period."""
        self.applied_command = command
        if self.diverged is not None:  # a failed step leaves the state where it was
            return
        tau = np.clip(command, self._low, self._high)
        self._actuation.GetMutableData().get_mutable_value().SetFromVector(
            self.state_map.to_actuation(tau))
        if not np.array_equal(f_ext, self._f_ext):
            self._set_push(f_ext)
        contact = np.zeros(2, dtype=bool)
        force_sum = np.zeros((2, 3))
        for _ in range(self.substeps):
            self._steps += 1
            try:
                self.simulator.AdvanceTo(self._steps * self.timestep)
            except RuntimeError as exc:
                reason = (str(exc).strip().splitlines() or ["step failed"])[0]
                self.diverged = f"Drake's step failed at t = {self.time:.3f} s ({reason})"
                return
            flags, force = foot_contacts(self._contact_port.Eval(self.plant_context),
                                         self._foot_indices)
            contact = flags  # the last step's contacts
            force_sum += force
        self._contact[:] = contact
        np.multiply(force_sum, 1.0 / self.substeps, out=self._force)

    def applied_force(self, measurement: Measurement) -> np.ndarray:
        """Ground force that acted on the robot during the last step (Drake's contacts) [N]."""
        return measurement.foot_force.sum(axis=0)

    def fell(self, measurement: Measurement) -> str | None:
        """A failed step has fallen; so has a floating base (the torso) tilted more than 60
        degrees from upright."""
        if self.diverged is not None:
            return self.diverged
        if self.robot.root_joint != "free_flyer":
            return None
        return tilt_fall(measurement.q)


def scale_masses(plant, context, factor: float) -> None:
    """Multiply every body's mass [kg] and rotational inertia [kg m^2] by ``factor`` (> 0) in
    ``context`` (the centre of mass of each body stays where it is)."""
    if not (np.isfinite(factor) and factor > 0):
        raise ConfigError("mass_scale", factor, "a finite factor > 0")
    from pydrake.multibody.tree import BodyIndex

    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        mass = body.get_mass(context)
        if mass > 0:
            body.SetMass(context, mass * factor)
