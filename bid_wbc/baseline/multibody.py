"""The Raibert hopping controller as a template of a multibody robot with feet (biped3d).

The same three parts as on the point mass (:mod:`bid_wbc.baseline.planner`, Raibert 1986), with
what a robot with legs and feet senses and needs, tracked by the same whole-body QP as BID
(:class:`~bid_wbc.trackers.MultibodyTracker`):

* **hopping height**: the stance leg is a spring along the line from the stance foot p to the
  CoM c, F_leg = k (r_TD - r) u in compression and k_e (r_TD - r) u in extension
  (:mod:`bid_wbc.baseline.leg`), with the extension stiffness k_e = k + 2 (E_des - E_b) /
  delta^2 from the energy the hop to Delta z_apex,des needs (the thrust).  The rest length of a
  stance is the leg length r_TD = |c - p| measured at its touch-down, so the force starts at
  zero whatever the CoM height at which the foot met the floor (the QP's contact ramp), and the
  stance ends when the leg is back at r_TD in extension (where the force is zero again).  The
  desired CoM force (28) is F_CoM,des = F_leg + m g; a force along c - p has no moment about
  the CoM.
* **forward speed**: the foot placement x_f = v T_s / 2 + k_v (v - v_des) relative to the CoM
  at the expected contact (:mod:`bid_wbc.baseline.placement`, heading frame, with the
  alternating sway of BID's Delta x_com,TD; T_s the last stance's measured duration).  The foot
  is not held below the CoM (a leg has mass): it follows BID's swing spline
  (:func:`~bid_wbc.template.swing.swing_state`) from its lift-off to the placement, the target
  updated every tick, landing when the CoM is predicted to cross z_TD = z_floor +
  sqrt(r0^2 - |x_f|^2) ((3)-(6), the point mass's touch-down), with a landing speed
  (:func:`landing_swing`) so that the contact comes at a definite time.
* **contact lead**: the foot meets the floor before that crossing (by 5-15 ms in steady running:
  the foot runs a few millimetres ahead of its reference).  Each touch-down measures by how much
  (the ``lead`` of its leg, filtered by :data:`LEAD_GAIN`), and the placement is made for the
  CoM at the contact expected that much earlier on the ballistic path.  Placed for the crossing,
  every foot landed a few centimetres ahead of x_f, which braked the robot to a steady speed
  6-8 % short of the command (x_f error / k_v).
* **posture**: Raibert's hip servo that holds the body upright in stance is the QP's
  angular-momentum task (the centre of pressure under the sole gives the moment, the CoM force
  is unchanged), as for BID; the heading is the joystick's.

Events: touch-down when the next stance foot's contact is sensed after ``min_flight_time`` of
flight (the foot lands where it is measured); the bottom at the first stance tick with
r_dot = u . c_dot >= 0; lift-off when r >= r_TD in extension, or after :data:`MAX_STANCE_FACTOR`
T_s (a leg that cannot extend back to r_TD).  Legs alternate.
"""
from __future__ import annotations

import numpy as np

from ..config import TemplateParams
from ..errors import ConfigError, NoPlanError
from ..template.phase import Phase, other_leg
from ..template.planner import TemplateOutput
from ..template.steering import Joystick
from ..template.swing import landing_term, swing_state
from .leg import extension_stiffness, leg_axis, leg_force, liftoff_energy, mechanical_energy
from .params import RaibertParams
from .planner import RaibertPlanner
from .prediction import PredictedStep, ballistic, predict_touchdown

MAX_STANCE_FACTOR = 2.0
"""A stance ends at the latest after this many design stance times T_s (the leg did not
extend back to its touch-down length)."""
ON_FLOOR = 0.01
"""A foot that lifted off within this height of the floor [m] swings with ``swing_height``."""
TOUCHDOWN_SPEED = 0.5
"""Downward speed [m/s] with which a swing foot's reference meets the floor, and keeps going
down after the landing time until the contact is sensed (:func:`landing_swing`)."""
LEAD_GAIN = 0.5
"""Each touch-down moves a leg's contact lead this fraction of the way to the one measured."""
MAX_LEAD = 0.06
"""Largest contact lead [s]."""


def landing_swing(lift_pos: np.ndarray, target: np.ndarray, t_lift: float, t_land: float,
                  t: float, lift_height: float, speed: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BID's swing spline (:func:`~bid_wbc.template.swing.swing_state`: position [m], velocity
    [m/s], acceleration [m/s^2]) with a landing speed: its height gets the landing term
    V T s^n (1 - s) of :func:`~bid_wbc.template.swing.landing_term` (V = ``speed``), zero with
    zero velocity at lift-off and zero with velocity -V at the landing time; after it the
    reference keeps going down at V (z = z_target - V (t - t_land)).  BID's spline lands with
    zero velocity, so that a millimetre of tracking error moves the contact by tens of
    milliseconds, or leaves the foot hovering above the floor."""
    pos, vel, acc = swing_state(lift_pos, target, t_lift, t_land, t, lift_height)
    duration = t_land - t_lift
    if t >= t_land:
        pos[2] = float(target[2]) - speed * (t - t_land)
        vel[2] = -speed
        return pos, vel, acc
    s = (t - t_lift) / duration
    if s > 0.0:
        z, vz, az = landing_term(s, duration, speed)
        pos[2] += z
        vel[2] += vz
        acc[2] += az
    return pos, vel, acc


class RaibertMultibodyPlanner(RaibertPlanner):
    """Raibert's controller for a multibody robot whose feet are sensed (module docstring).

    ``params``, ``gains``, ``dt``, ``joystick`` as :class:`RaibertPlanner`; ``foot_start``
    (2, 3): where the feet are at the start [m] (their first swing starts there).  :meth:`step`
    needs the sensed contacts and the measured feet.
    """

    def __init__(self, params: TemplateParams, gains: RaibertParams, dt: float,
                 joystick: Joystick, foot_start: np.ndarray, t0: float = 0.0):
        super().__init__(params, gains, dt, joystick, t0)
        self.lift_pos = np.array(foot_start, dtype=float).reshape(2, 3)
        self.rest_length = gains.leg_length  # r_TD of the current stance [m]
        self.max_stance = MAX_STANCE_FACTOR * params.stance_time
        self.lead = np.zeros(2)       # per leg: how early its contact comes [s]
        self.crossing = np.full(2, t0)  # per leg: predicted time of the CoM at z_TD [s]

    # ------------------------------------------------------------------ events
    def _touch_down_at(self, t: float, com_pos: np.ndarray, com_vel: np.ndarray,
                       foot: np.ndarray) -> None:
        self.machine.start_stance()
        self.foot = np.array(foot, dtype=float)
        self.rest_length = leg_axis(com_pos, self.foot)[1]
        self.stiffness = self.gains.leg_stiffness
        self.extending = False
        self.t_touchdown = t
        self.td_pos = np.array(com_pos, dtype=float)
        self.td_vel = np.array(com_vel, dtype=float)

    def _start_extension(self, com_pos: np.ndarray, com_vel: np.ndarray, length: float) -> None:
        """At the bottom: k_e = k + 2 (E_des - E_b) / delta^2, delta = r_TD - r_b."""
        p, k = self.params, self.gains.leg_stiffness
        compression = self.rest_length - length
        energy = mechanical_energy(p.mass, p.gravity, p.z_floor, com_pos, com_vel, k, compression)
        target = liftoff_energy(p.mass, p.gravity, p.apex_height,
                                self.aim_velocity(0.0, self.machine.stance_leg))
        self.stiffness = extension_stiffness(k, compression, target - energy, p.mass, p.gravity,
                                             self.min_hop)
        self.extending = True

    def _lift_off_from(self, t: float, foot: np.ndarray) -> None:
        leg = self.machine.stance_leg
        self._lift_off(t)
        self.lift_pos[leg] = foot  # the swing starts where the foot is

    # ------------------------------------------------------------------ predictions
    def _step_from_flight(self, t: float, pos: np.ndarray, vel: np.ndarray, leg: int,
                          base: float) -> PredictedStep:
        """The expected step of ``leg`` after a force-free flight from ``pos``, ``vel`` that
        starts ``base`` seconds after ``t``: the CoM reaches z_TD = z_floor + sqrt(r0^2 -
        |x_f|^2) after Delta t_TD (6) (kept in ``crossing``, the swing's landing time), and the
        contact is expected the leg's ``lead`` earlier, with the foot at x_f from the CoM there."""
        p, r0 = self.params, self.gains.leg_length
        dt_td, com, com_vel, foot = predict_touchdown(
            pos, vel, leg, lambda v, h, leg_: self.offset(v, base + h, leg_), r0, p.z_floor,
            p.gravity)
        self.crossing[leg] = t + base + dt_td
        contact = max(dt_td - float(self.lead[leg]), 0.0)
        if contact < dt_td:
            com, com_vel = ballistic(pos, vel, contact, p.gravity)
            offset = self.offset(vel, base + contact, leg)
            foot = np.array((com[0] + offset[0], com[1] + offset[1], p.z_floor))
        return self._step_at(leg, t + base + contact, com, com_vel, foot, t)

    def _preview(self, t: float, com_pos: np.ndarray, com_vel: np.ndarray
                 ) -> tuple[PredictedStep, PredictedStep, PredictedStep | None]:
        """The next two expected steps, and in stance the current one, whose lift-off is
        expected no earlier than the next tick (a stance that outlasts the last one)."""
        if self.machine.phase is not Phase.STANCE:
            return super()._preview(t, com_pos, com_vel)
        current = self._step_at(self.machine.stance_leg, self.t_touchdown, self.td_pos,
                                self.td_vel, self.foot, t)
        current = current._replace(t_liftoff=max(current.t_liftoff, t + self.dt))
        first = self._step_from_flight(t, current.com_lo, current.vel_lo,
                                       other_leg(current.leg), current.t_liftoff - t)
        second = self._step_from_flight(t, first.com_lo, first.vel_lo, other_leg(first.leg),
                                        first.t_liftoff - t)
        return first, second, current

    # ------------------------------------------------------------------ the tick
    def step(self, t: float, com_pos: np.ndarray, com_vel: np.ndarray,
             foot_contact: np.ndarray | None = None,
             feet: np.ndarray | None = None) -> TemplateOutput:
        """Command the tick starting at ``t`` [s] from the measured CoM state (3,) [m], [m/s],
        the sensed ``foot_contact`` (2,) and the measured ``feet`` (2, 3) [m] (sole frames).

        Raises :class:`NoPlanError` when the CoM is at or below the floor."""
        p = self.params
        machine = self.machine
        if foot_contact is None or feet is None:
            raise ConfigError("controller", "raibert", "the Raibert template of a multibody "
                              "robot needs the sensed contacts and measured feet")
        if not float(com_pos[2]) > p.z_floor:
            raise NoPlanError(f"CoM at z = {float(com_pos[2]):.4g} m is at or below the floor "
                              f"z = {p.z_floor:g} m",
                              {"com_pos": np.array(com_pos), "com_vel": np.array(com_vel)})
        if machine.phase is Phase.STANCE:
            u, length = leg_axis(com_pos, self.foot)
            if not self.extending and float(u @ com_vel) >= 0.0:
                self._start_extension(com_pos, com_vel, length)
            if (self.extending and length >= self.rest_length) \
                    or machine.t_stance >= self.max_stance - 1e-9 * self.dt:
                self._lift_off_from(t, feet[machine.stance_leg])
        if machine.phase is Phase.FLIGHT:
            leg = machine.next_leg
            if foot_contact[leg] and machine.t_flight >= p.min_flight_time - 1e-9 * self.dt:
                lead = min(max(float(self.crossing[leg]) - t, 0.0), MAX_LEAD)
                self.lead[leg] += LEAD_GAIN * (lead - self.lead[leg])
                self._touch_down_at(t, com_pos, com_vel, feet[leg])

        first, second, current = self._preview(t, com_pos, com_vel)
        stance_leg = machine.stance_leg
        foot_refs, foot_vel, foot_acc = np.empty((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))
        for step in (first, second):
            leg = step.leg
            if leg == stance_leg:
                continue
            on_floor = self.lift_pos[leg, 2] <= p.z_floor + ON_FLOOR
            foot_refs[leg], foot_vel[leg], foot_acc[leg] = landing_swing(
                self.lift_pos[leg], step.foot, self.lift_time[leg], self.crossing[leg], t,
                p.swing_height if on_floor else 0.0, TOUCHDOWN_SPEED)
        if stance_leg >= 0:
            foot_refs[stance_leg] = self.foot
            f_leg = leg_force(self.stiffness, self.rest_length, com_pos, self.foot, com_vel,
                              0.5 * self.dt)
            td_target = first.com_td
        else:
            f_leg = np.zeros(3)
            if self._td_target is None:  # lift-off (or the start): predict from this state
                self._td_target = first.com_td
            td_target = self._td_target
        out = TemplateOutput(
            phase=machine.phase, stance_leg=stance_leg, t_stance=machine.t_stance,
            t_flight=machine.t_flight, f_com_des=f_leg + self.gravity_force, f_leg_des=f_leg,
            foot_targets=np.array((first.foot, second.foot)), target_legs=(first.leg, second.leg),
            foot_refs=foot_refs, stance=None, preview=(first, second), foot_vel=foot_vel,
            foot_acc=foot_acc, stance_legs=(stance_leg,) if stance_leg >= 0 else (),
            com_td_target=np.array(td_target))
        self._current = current
        machine.advance()
        return out

