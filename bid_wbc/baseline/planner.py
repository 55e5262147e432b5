"""The Raibert hopping controller on the point-mass biped: the loop's second template.

Raibert (1986, "Legged Robots That Balance") splits running into three independent parts,
each of which is one module here:

* **hopping height**: a spring leg with a thrust in the extension phase
  (:mod:`bid_wbc.baseline.leg`: F_leg = k (r0 - r) u in compression, k_e (r0 - r) u in
  extension, k_e from the energy the hop to Delta z_apex,des needs);
* **forward speed**: the foot placement x_f = v T_s / 2 + k_v (v - v_des) at touch-down, in the
  heading frame, T_s the last stance's measured duration (:mod:`bid_wbc.baseline.placement`);
* **posture**: none (a point mass has no attitude); the heading is the joystick's psi.

Legs alternate, one leg in stance at a time (Raibert's one-leg controller drives each stance
of a biped); the lateral sway of BID (Delta x_com,TD) enters through the lateral desired
velocity (:func:`~bid_wbc.baseline.placement.desired_velocity`).  Phases (the state machine):

* flight -> stance (touch-down) when the foot, held at the placement offset p at the rest
  length below the CoM, reaches the floor: z - z_floor <= sqrt(r0^2 - |p|^2) while z_dot < 0;
  the foot is placed on the floor at c_xy + p;
* compression -> extension at the bottom, the first stance tick with r_dot >= 0 (k_e is set);
* stance -> flight (lift-off) when the leg is back at its rest length in extension, r >= r0
  (where the force k_e (r0 - r) reaches zero); the stance's duration becomes the next T_s.

:class:`RaibertPlanner` has the :class:`~bid_wbc.template.BidPlanner` interface:
``step(t, com, com_vel, foot_contact, feet)`` returns a :class:`~bid_wbc.template.TemplateOutput`.
"""
from __future__ import annotations

import numpy as np

from ..config import TemplateParams
from ..errors import ConfigError, NoPlanError
from ..template.phase import Phase, PhaseMachine, other_leg
from ..template.planner import TemplateOutput
from ..template.steering import LEFT, RIGHT, Joystick
from ..template.swing import swing_state
from .leg import (MIN_HOP_FRACTION, extension_stiffness, leg_axis, leg_force, liftoff_energy,
                  mechanical_energy)
from .params import RaibertParams
from .placement import (desired_velocity, flight_time_in_place, foot_offset, heading_rotation,
                        leg_height, sway_speed)
from .prediction import (PredictedStep, ballistic_path, peak_compression, predict_touchdown,
                         stance_path, symmetric_liftoff)


class RaibertPlanner:
    """Raibert's hopping controller for the point mass with two massless legs.

    ``params``: the design values shared with BID (mass m, gravity g, z_floor, Delta z_apex,des,
    the initial stance-time estimate T_s, Delta x_com,TD, swing-foot lift, first stance leg);
    ``gains``: r0, k, k_v; ``dt``: control period [s]; ``joystick``: the steering state the loop
    integrates each tick (velocity in the heading frame and yaw rate).

    The :class:`~bid_wbc.template.TemplateOutput` it returns: ``f_leg_des`` the leg force
    (along the leg, zero in flight), ``f_com_des = f_leg_des + m g``; ``foot_targets`` the next
    two expected foot placements (:mod:`bid_wbc.baseline.prediction`) and ``target_legs``
    their legs; ``foot_refs`` the stance foot, the next foot held at its placement in flight,
    the other one on a swing spline (:func:`~bid_wbc.template.swing_state`) from its lift-off to
    where it will be held; ``stance`` None (no stance plan); ``preview`` the next two
    :class:`~bid_wbc.baseline.prediction.PredictedStep`; ``com_td_target`` the CoM position the
    controller expects at the next touch-down: in flight, the ballistic prediction made at
    lift-off from the measured lift-off state to the touch-down height (held through the
    flight, so that the CoM at touch-down minus it measures what disturbed the flight); in
    stance, the expected next touch-down after the symmetric lift-off.
    """

    def __init__(self, params: TemplateParams, gains: RaibertParams, dt: float,
                 joystick: Joystick, t0: float = 0.0):
        if not dt > 0:
            raise ConfigError("dt", dt, "must be > 0 [s]")
        if params.gait != "alternating":
            raise ConfigError("template.gait", params.gait,
                              "the Raibert baseline runs alternating legs only")
        gains.check(params.mass, params.gravity, params.apex_height)
        self.params = params
        self.gains = gains
        self.dt = dt
        self.joystick = joystick
        g = params.gravity
        self.gravity_force = np.array([0.0, 0.0, -params.mass * g])  # m g
        leg = LEFT if params.first_stance_leg == "left" else RIGHT
        self.machine = PhaseMachine(dt=dt, stance_time=params.stance_time, next_leg=leg)
        self.stance_time = params.stance_time  # T_s of the placement law: the last stance's
        self.sway = sway_speed(params.sway_offset,
                               flight_time_in_place(params.apex_height, gains.leg_length, g))
        self.min_hop = MIN_HOP_FRACTION * (params.apex_height - gains.leg_length)
        self.compression = peak_compression(params.mass, g, gains.leg_stiffness,
                                            params.apex_height - gains.leg_length)
        self.lift_pos = np.array([np.append(joystick.touchdown_target(0.0, leg_, params.sway_offset),
                                            params.z_floor) for leg_ in (LEFT, RIGHT)])
        self.lift_time = np.array([t0, t0])
        self.foot: np.ndarray | None = None   # the stance foot
        self.stiffness = gains.leg_stiffness   # k in compression, k_e in extension
        self.extending = False
        self.t_touchdown = t0
        self.td_pos = np.zeros(3)
        self.td_vel = np.zeros(3)
        self._td_target: np.ndarray | None = None
        self._current: PredictedStep | None = None  # the stance of the last tick (for drawing)

    # ------------------------------------------------------------------ placement
    def offset(self, com_vel: np.ndarray, horizon: float, leg: int) -> np.ndarray:
        """Placement offset (2,) [m] of ``leg`` for a touch-down ``horizon`` seconds ahead at
        CoM velocity ``com_vel``: the law in the heading frame psi + psi_dot * horizon."""
        joystick = self.joystick
        return foot_offset(com_vel, joystick.vel, joystick.yaw + joystick.yaw_rate * horizon, leg,
                           self.stance_time, self.gains.placement_gain, self.sway,
                           self.gains.leg_length)

    def aim_velocity(self, horizon: float, leg: int) -> np.ndarray:
        """World horizontal velocity (2,) the placement law aims at after a stance of ``leg``
        that starts ``horizon`` seconds ahead."""
        joystick = self.joystick
        rotation = heading_rotation(joystick.yaw + joystick.yaw_rate * horizon)
        return rotation @ desired_velocity(joystick.vel, leg, self.sway)

    def _held_foot(self, com_pos: np.ndarray, com_vel: np.ndarray, leg: int):
        """Position, velocity and acceleration (3,) of the foot of ``leg`` held at its placement
        at the rest length below the CoM (not below the floor)."""
        p = self.params
        offset = self.offset(com_vel, 0.0, leg)
        z = float(com_pos[2]) - leg_height(offset, self.gains.leg_length)
        pos = np.array((com_pos[0] + offset[0], com_pos[1] + offset[1], max(z, p.z_floor)))
        if z > p.z_floor:
            return pos, np.array(com_vel, dtype=float), np.array((0.0, 0.0, -p.gravity))
        return pos, np.array((com_vel[0], com_vel[1], 0.0)), np.zeros(3)

    # ------------------------------------------------------------------ events
    def _touch_down(self, t: float, com_pos: np.ndarray, com_vel: np.ndarray,
                    offset: np.ndarray) -> None:
        self.machine.start_stance()
        self.foot = np.array((com_pos[0] + offset[0], com_pos[1] + offset[1], self.params.z_floor))
        self.stiffness = self.gains.leg_stiffness
        self.extending = False
        self.t_touchdown = t
        self.td_pos = np.array(com_pos, dtype=float)
        self.td_vel = np.array(com_vel, dtype=float)

    def _start_extension(self, com_pos: np.ndarray, com_vel: np.ndarray, length: float) -> None:
        """At the bottom: k_e = k + 2 (E_des - E_b) / delta^2 (:mod:`bid_wbc.baseline.leg`)."""
        p, k = self.params, self.gains.leg_stiffness
        compression = self.gains.leg_length - length
        energy = mechanical_energy(p.mass, p.gravity, p.z_floor, com_pos, com_vel, k, compression)
        target = liftoff_energy(p.mass, p.gravity, p.apex_height, self.aim_velocity(0.0, self.machine.stance_leg))
        self.stiffness = extension_stiffness(k, compression, target - energy, p.mass, p.gravity,
                                             self.min_hop)
        self.extending = True

    def _lift_off(self, t: float) -> None:
        machine = self.machine
        leg = machine.stance_leg
        self.stance_time = machine.t_stance  # measured T_s for the next placements
        self.lift_pos[leg] = self.foot
        self.lift_time[leg] = t
        machine.start_flight()
        self.foot = None
        self.stiffness = self.gains.leg_stiffness
        self.extending = False
        self._td_target = None  # the flight's prediction is made from the lift-off state

    # ------------------------------------------------------------------ predictions
    def _step_from_flight(self, t: float, pos: np.ndarray, vel: np.ndarray, leg: int,
                          base: float) -> PredictedStep:
        """The expected step of ``leg`` after a force-free flight from ``pos``, ``vel`` that
        starts ``base`` seconds after ``t``."""
        p, r0 = self.params, self.gains.leg_length
        dt_td, com, com_vel, foot = predict_touchdown(
            pos, vel, leg, lambda v, h, leg_: self.offset(v, base + h, leg_), r0, p.z_floor,
            p.gravity)
        t_td = t + base + dt_td
        return self._step_at(leg, t_td, com, com_vel, foot, t)

    def _step_at(self, leg: int, t_td: float, com: np.ndarray, com_vel: np.ndarray,
                 foot: np.ndarray, t: float) -> PredictedStep:
        """A step from its touch-down, with the symmetric lift-off."""
        p = self.params
        com_lo, vel_lo = symmetric_liftoff(com, foot, self.aim_velocity(t_td - t, leg),
                                           p.z_apex_des, p.gravity)
        return PredictedStep(leg, t_td, com, com_vel, foot, t_td + self.stance_time, com_lo, vel_lo)

    def _preview(self, t: float, com_pos: np.ndarray, com_vel: np.ndarray
                 ) -> tuple[PredictedStep, PredictedStep, PredictedStep | None]:
        """The next two expected steps, and in stance the current one."""
        machine = self.machine
        if machine.phase is Phase.STANCE:
            current = self._step_at(machine.stance_leg, self.t_touchdown, self.td_pos,
                                    self.td_vel, self.foot, t)
            first = self._step_from_flight(t, current.com_lo, current.vel_lo,
                                           other_leg(current.leg), current.t_liftoff - t)
        else:
            current = None
            first = self._step_from_flight(t, com_pos, com_vel, machine.next_leg, 0.0)
        second = self._step_from_flight(t, first.com_lo, first.vel_lo, other_leg(first.leg),
                                        first.t_liftoff - t)
        return first, second, current

    # ------------------------------------------------------------------ the tick
    def step(self, t: float, com_pos: np.ndarray, com_vel: np.ndarray,
             foot_contact: np.ndarray | None = None,
             feet: np.ndarray | None = None) -> TemplateOutput:
        """Command the tick starting at ``t`` [s] from the measured CoM state (3,) [m], [m/s].

        ``foot_contact`` and ``feet`` are accepted for the loop's interface and not used (the
        touch-down is the point mass's foot event).  Raises :class:`NoPlanError` when the CoM
        is at or below the floor.
        """
        p, r0 = self.params, self.gains.leg_length
        machine = self.machine
        z, zdot = float(com_pos[2]), float(com_vel[2])
        if not z > p.z_floor:
            raise NoPlanError(f"CoM at z = {z:.4g} m is at or below the floor z = {p.z_floor:g} m",
                              {"com_pos": np.array(com_pos), "com_vel": np.array(com_vel)})
        if machine.phase is Phase.STANCE:
            u, length = leg_axis(com_pos, self.foot)
            if not self.extending and float(u @ com_vel) >= 0.0:
                self._start_extension(com_pos, com_vel, length)
            if self.extending and length >= r0:
                self._lift_off(t)
        if machine.phase is Phase.FLIGHT:
            offset = self.offset(com_vel, 0.0, machine.next_leg)
            if zdot < 0.0 and z - p.z_floor <= leg_height(offset, r0):
                self._touch_down(t, com_pos, com_vel, offset)
                u, length = leg_axis(com_pos, self.foot)
                if float(u @ com_vel) >= 0.0:
                    self._start_extension(com_pos, com_vel, length)

        first, second, current = self._preview(t, com_pos, com_vel)
        stance_leg = machine.stance_leg
        foot_refs, foot_vel, foot_acc = np.empty((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))
        for leg in (LEFT, RIGHT):
            if leg == stance_leg:
                foot_refs[leg] = self.foot
            elif stance_leg < 0 and leg == machine.next_leg:
                foot_refs[leg], foot_vel[leg], foot_acc[leg] = self._held_foot(com_pos, com_vel, leg)
            else:  # swinging to where it will be held from the next lift-off on
                target = self._held_foot(com_pos, com_vel, leg)[0]
                t_held = current.t_liftoff if current is not None else first.t_liftoff
                on_floor = self.lift_pos[leg, 2] <= p.z_floor + 0.01
                foot_refs[leg], foot_vel[leg], foot_acc[leg] = swing_state(
                    self.lift_pos[leg], target, self.lift_time[leg], t_held, t,
                    p.swing_height if on_floor else 0.0)

        if stance_leg >= 0:
            f_leg = leg_force(self.stiffness, r0, com_pos, self.foot, com_vel, 0.5 * self.dt)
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

    # ------------------------------------------------------------------ drawing
    def planned_path(self, out: TemplateOutput, t: float, com_pos: np.ndarray,
                     com_vel: np.ndarray, points_per_segment: int = 8) -> np.ndarray:
        """The expected CoM path for drawing, (5 * points_per_segment, 3) [m]: in flight the rest
        of the flight, the next stance, its flight, the stance after and its flight; in stance
        the rest of the stance, its flight, the next stance, its flight and the stance after.
        Stances are drawn as :func:`~bid_wbc.baseline.prediction.stance_path` between the
        expected touch-down and the symmetric lift-off, flights as ballistic arcs."""
        n, g, depth = points_per_segment, self.params.gravity, self.compression
        first, second = out.preview
        current = self._current

        def flight(step: PredictedStep, nxt: PredictedStep) -> np.ndarray:
            return ballistic_path(step.com_lo, step.vel_lo, nxt.t_touchdown - step.t_liftoff, g, n)

        if current is not None:
            fraction = out.t_stance / max(self.stance_time, 1e-9)
            rest = stance_path(current.com_td, current.com_lo, depth, n, fraction)
            fade = np.linspace(1.0, 0.0, n)[:, None]
            rest += fade * (np.asarray(com_pos, dtype=float) - rest[0])  # starts at the CoM
            segments = [rest, flight(current, first), stance_path(first.com_td, first.com_lo, depth, n),
                        flight(first, second), stance_path(second.com_td, second.com_lo, depth, n)]
        else:
            after = self._step_from_flight(t, second.com_lo, second.vel_lo, other_leg(second.leg),
                                           second.t_liftoff - t)
            segments = [ballistic_path(com_pos, com_vel, first.t_touchdown - t, g, n),
                        stance_path(first.com_td, first.com_lo, depth, n), flight(first, second),
                        stance_path(second.com_td, second.com_lo, depth, n), flight(second, after)]
        return np.vstack(segments)
