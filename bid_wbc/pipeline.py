"""What the loop drives each tick: a plant and the tracker that turns the template's output into
that plant's command.

* :class:`PointMassPipeline`: the paper's point mass; the tracker (direct, projection (29) or the
  whole-body QP on the point-mass model) gives the leg force; touch-down is the paper's CoM event.
* :class:`MultibodyPipeline`: a URDF robot with feet (``rigid_foot``) simulated in MuJoCo; the
  CoM state comes from Pinocchio on the measured ``q``, ``v``; the whole-body QP
  (:class:`~bid_wbc.wbc.multibody.MultibodyController`) gives the joint torques; touch-down is
  sensed from the feet's contacts.

Both offer ``plant``, ``sensed_contact``, :meth:`com_state`, :meth:`feet`, :meth:`track` and
:meth:`fall_reason`; :func:`bid_wbc.run.simulate` is the one loop over them.  For the fault
models (:mod:`bid_wbc.sim.faults`) they also offer :meth:`shifted` (a measurement whose CoM
state is off by given offsets), :meth:`true_com_state` and :meth:`true_feet`; the plant's mass
is the template's times ``mass_scale``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .config import ControllerConfig
from .errors import ConfigError
from .log import multibody_fields
from .sim import PointMassBiped
from .sim.plant import Measurement
from .sim.point_mass import PointMassCommand
from .template import Joystick, TemplateOutput
from .tracking import DirectTracker, ProjectionTracker, WbcTracker, active_bits

MAX_TILT = math.radians(60.0)  # a torso tilted further than this has fallen
TERRAIN_LEG_LIMIT = 2.0
"""On terrain the point mass falls when a stance leg is longer than this many Delta z_TD,des."""


class TickResult(NamedTuple):
    """The tracker's answer for one tick: the plant ``command``, the contact force it plans on
    the robot ``f_contact`` (3,) [N], QP status / iterations / binding groups, joint torques
    ``tau`` (n_actuated,) [N m] (empty for the point mass), the QP's force on each foot
    ``foot_force`` (2, 3) [N] (multibody only)."""

    command: object
    f_contact: np.ndarray
    qp_status: int
    qp_iterations: int
    qp_active: int
    tau: np.ndarray
    foot_force: np.ndarray | None = None


def wbc_settings(controller: ControllerConfig, strict: bool):
    """The controller's ``[wbc]`` table as :class:`~bid_wbc.wbc.WbcSettings`."""
    from .wbc import WbcSettings

    settings = WbcSettings.from_table(controller.wbc,
                                      str(controller.path) if controller.path else None)
    return settings.with_strict(True) if strict else settings


def controller_robot(robot, settings, controller: ControllerConfig):
    """``robot`` with the posture of the controller's ``[wbc.posture]`` joint angles (itself
    when the table is empty); a joint the robot lacks is a ConfigError naming
    ``wbc.posture.<joint>``."""
    return robot.with_posture(settings.posture, "wbc.posture",
                              str(controller.path) if controller.path else None)


def check_mass(controller: ControllerConfig, robot) -> None:
    """The template plans the CoM force for its mass: it must be the robot's."""
    params = controller.template
    if abs(robot.mass - params.mass) > 1e-6 * params.mass:
        raise ConfigError("template.mass", params.mass,
                          f"must equal the mass of robot {robot.name!r} ({robot.mass:g} kg): the "
                          "template plans the CoM force for this mass", str(controller.path))


class PointMassPipeline:
    """The paper's point mass and one of its trackers ("qp", "projection", "direct")."""

    sensed_contact = False

    def __init__(self, controller: ControllerConfig, tracker: str, robot, com_pos, com_vel,
                 feet: np.ndarray, dt: float, strict_qp: bool = False, mass_scale: float = 1.0,
                 ground=None):
        params = controller.template
        self.plant = PointMassBiped(params.mass * mass_scale, params.gravity, com_pos, com_vel,
                                    feet, dt, ground)
        # on terrain (a PlantGround) the feet land on the ground: the contact is sensed
        self.sensed_contact = ground is not None
        self._leg_limit = TERRAIN_LEG_LIMIT * params.touchdown_height
        if tracker == "direct":
            self.tracker = DirectTracker()
        elif tracker == "projection":
            self.tracker = ProjectionTracker()
        else:
            check_mass(controller, robot)
            self.tracker = WbcTracker(robot, wbc_settings(controller, strict_qp), params.mass,
                                      params.gravity)
        self._empty = np.zeros(0)

    def log_fields(self) -> dict:
        return {}

    def com_state(self, meas: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """The point mass measures its CoM directly (q, v of its translation root)."""
        return meas.q, meas.v

    def shifted(self, meas: Measurement, pos_offset: np.ndarray,
                vel_offset: np.ndarray) -> Measurement:
        """``meas`` with its CoM position off by ``pos_offset`` [m] and its velocity by
        ``vel_offset`` [m/s] (q, v are the CoM state)."""
        return meas._replace(q=meas.q + pos_offset, v=meas.v + vel_offset)

    def true_com_state(self, meas: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """The CoM state of an uncorrupted measurement [m], [m/s]."""
        return meas.q, meas.v

    def true_feet(self, feet: np.ndarray, pos_offset: np.ndarray) -> np.ndarray:
        """Where the feet really are: the massless feet are where they were put."""
        return feet

    def feet(self) -> np.ndarray | None:
        """Measured feet for the template's swing splines: None on the flat floor (the massless
        feet are where the template put them), the plant's feet on terrain (2, 3) [m]."""
        return self.plant.feet.copy() if self.sensed_contact else None

    def track(self, t: float, meas: Measurement, out: TemplateOutput, com_pos, com_vel,
              joystick: Joystick, yaw_rate: float) -> tuple[TickResult, np.ndarray]:
        """The leg force for the tick at ``t`` [s], and where the feet are during it (2, 3)."""
        feet = out.foot_refs  # massless feet follow their references; the stance foot is held
        if self.sensed_contact:  # on terrain: where the feet land (place_feet is idempotent)
            self.plant.place_feet(feet, out.stance_leg)
            feet = self.plant.feet.copy()
        stance_foot = feet[out.stance_leg] if out.stance_leg >= 0 else None
        tracked = self.tracker.track(com_pos, com_vel, stance_foot, out.f_leg_des)
        command = PointMassCommand(tracked.f_leg, feet, out.stance_leg)
        return TickResult(command, tracked.f_leg, tracked.qp_status, tracked.qp_iterations,
                          tracked.qp_active, self._empty), feet

    def applied_force(self, meas_after: Measurement, tick: TickResult) -> np.ndarray:
        """Leg force that acted on the CoM during the tick [N]."""
        return tick.f_contact

    def fall_reason(self, meas: Measurement) -> str | None:
        """On terrain: a stance foot down in the void between stepping stones, or a stance leg
        longer than :data:`TERRAIN_LEG_LIMIT` Delta z_TD,des (a foot the CoM has run away from)
        has fallen.  On the flat floor the paper's point mass never falls here."""
        plant = self.plant
        ground = plant.ground
        if ground is None or plant.stance_leg < 0:
            return None
        foot = plant.feet[plant.stance_leg]
        if ground.terrain.kind == "stones" and foot[2] <= ground.current.floor + 1e-9:
            return f"stance foot at ({foot[0]:.3f}, {foot[1]:.3f}) m missed the stones"
        d = meas.q[:3] - foot
        length = math.sqrt(d @ d)
        if not length <= self._leg_limit:
            return f"stance leg {length:.3g} m longer than {self._leg_limit:g} m on terrain"
        return None

    def write_log(self, arrays: dict, k: int, meas: Measurement, tick: TickResult,
                  meas_after: Measurement, applied: TickResult) -> None:
        return None


class MultibodyPipeline:
    """A URDF robot with feet in MuJoCo, tracked by the whole-body QP (torques)."""

    sensed_contact = True

    def __init__(self, controller: ControllerConfig, robot, com_pos, com_vel, dt: float,
                 strict_qp: bool = False, mass_scale: float = 1.0, terrain=None):
        from .sim.mujoco_plant import MujocoPlant
        from .wbc.multibody import MultibodyController

        check_mass(controller, robot)
        params = controller.template
        settings = wbc_settings(controller, strict_qp)
        # the controller's [wbc.posture] angles: the posture task's reference and the first pose
        robot = controller_robot(robot, settings, controller)
        self.robot = robot
        self.wbc = MultibodyController(robot, settings, params.gravity)
        q0 = robot.configuration_from_com(com_pos)
        v0 = robot.velocity_from_com(com_vel)
        self.plant = MujocoPlant(robot, dt, q0, v0, mass_scale=mass_scale, terrain=terrain)
        self._truth = None  # Pinocchio data for the true CoM state (runs with faults only)
        self.wbc.observe(q0, v0)
        self.initial_feet = self.wbc.foot_positions()  # the template's first swing starts here
        self._limits = robot.torque_limits
        self._neg_limits = -self._limits
        self._touched = np.zeros(2, dtype=bool)
        self._touch_time = np.zeros(2)
        from .wbc.multibody import FootCommand, SwingReference

        self._command_types = (FootCommand, SwingReference)

    def log_fields(self) -> dict:
        robot = self.robot
        return multibody_fields(robot.nq, robot.nv, robot.n_actuated)

    def com_state(self, meas: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """CoM position [m] and velocity [m/s] from Pinocchio on the measured q, v."""
        return self.wbc.observe(meas.q, meas.v)

    def shifted(self, meas: Measurement, pos_offset: np.ndarray,
                vel_offset: np.ndarray) -> Measurement:
        """``meas`` with the floating base moved by ``pos_offset`` [m] and its linear velocity
        changed by ``vel_offset`` [m/s] (world frame): every body moves with it, so the CoM
        state is off by exactly these offsets (and so are the feet, by ``pos_offset``)."""
        import pinocchio as pin

        q, v = meas.q.copy(), meas.v.copy()
        q[:3] += pos_offset
        rotation = pin.XYZQUATToSE3(q[:7]).rotation
        v[:3] += rotation.T @ vel_offset  # the base's linear velocity is in the base frame
        return meas._replace(q=q, v=v)

    def true_com_state(self, meas: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """The CoM position [m] and velocity [m/s] of the true ``meas`` (Pinocchio, its own
        data: the controller's observed state is not touched)."""
        import pinocchio as pin

        model = self.robot.model
        if self._truth is None:
            self._truth = model.createData()
        com = pin.centerOfMass(model, self._truth, meas.q, meas.v)
        return np.array(com), np.array(self._truth.vcom[0])

    def true_feet(self, feet: np.ndarray, pos_offset: np.ndarray) -> np.ndarray:
        """Where the feet really are: the measured ones moved back by the position offset."""
        return feet - pos_offset

    def feet(self) -> np.ndarray:
        """(2, 3) sole centres at the observed state [m]."""
        return self.wbc.foot_positions()

    def track(self, t: float, meas: Measurement, out: TemplateOutput, com_pos, com_vel,
              joystick: Joystick, yaw_rate: float) -> tuple[TickResult, np.ndarray]:
        """The joint torques for the tick at ``t`` [s], and the sole centres (2, 3) [m]."""
        FootCommand, SwingReference = self._command_types
        # a stance foot is a contact of the QP from its own touch-down on (with two feet, the
        # second may land a few ticks after the first); until then it keeps approaching its
        # target on the floor
        if out.t_stance == 0.0:
            self._touched[:] = False
        for leg in out.stance_legs:
            if not self._touched[leg] and (meas.foot_contact[leg] or len(out.stance_legs) == 1):
                self._touched[leg] = True
                self._touch_time[leg] = out.t_stance
        contacts = tuple(leg for leg in out.stance_legs if self._touched[leg])
        swing = {leg: SwingReference(out.foot_refs[leg], out.foot_vel[leg], out.foot_acc[leg])
                 for leg in (0, 1) if leg not in contacts}
        age = out.t_stance - self._touch_time
        # a swing foot lands turned to the heading of the middle of its stance: in a turn the
        # torso, held by the planted foot, then lags the joystick by no more than it leads
        first = out.preview[0]
        ahead = max(first.t_start - t, 0.0) + 0.5 * first.stance_time
        command = FootCommand(contacts, out.f_com_des, age, swing, joystick.yaw, yaw_rate,
                              swing_heading=joystick.yaw + yaw_rate * ahead)
        result = self.wbc.solve(command)
        # the QP meets the limits to its tolerance; the actuators never exceed them
        tau = np.clip(result.tau, self._neg_limits, self._limits)
        tick = TickResult(tau, result.f_contact, int(result.status), result.iterations,
                          active_bits(result.active), tau, result.foot_force)
        return tick, self.wbc.foot_positions()

    def applied_force(self, meas_after: Measurement, tick: TickResult) -> np.ndarray:
        """Ground force that acted on the robot during the tick (MuJoCo's contacts) [N]."""
        return meas_after.foot_force.sum(axis=0)

    def fall_reason(self, meas: Measurement) -> str | None:
        """A torso tilted more than 60 degrees has fallen; so has a simulation that diverged."""
        if self.plant.diverged is not None:
            return self.plant.diverged
        rotation = self.wbc.torso_rotation()
        tilt = math.acos(min(1.0, max(-1.0, rotation[2, 2])))
        if tilt > MAX_TILT:
            return f"torso tilt {math.degrees(tilt):.0f} degrees exceeds 60"
        return None

    def write_log(self, arrays: dict, k: int, meas: Measurement, tick: TickResult,
                  meas_after: Measurement, applied: TickResult) -> None:
        """Row ``k`` of the multibody fields: the true state, the torques ``applied`` (the
        command of ``tick`` unless delayed), the QP's planned forces of ``tick``."""
        arrays["q"][k] = meas.q
        arrays["v"][k] = meas.v
        arrays["tau"][k] = applied.tau
        arrays["foot_contact"][k] = meas.foot_contact
        arrays["foot_force"][k] = meas_after.foot_force
        arrays["foot_force_qp"][k] = tick.foot_force
