"""The BID template: phase machine, continuous replanning, desired CoM force and foot targets.

Each control tick the planner reads the measured CoM state and the joystick and returns a
:class:`TemplateOutput`.  In flight it replans from the current state (Sec. III-F): it predicts
the touch-down (3)-(7), plans the next stance, predicts that stance's take-off and flight and
plans the stance after it, so both upcoming foot targets are known at every tick (Sec. III-E).
At touch-down the stance is planned once from the measured state and then played back as
feed-forward in t_s, as in the paper; during stance the two stances after it are previewed.
With ``template.replan_stance`` (off by default) the rest of the stance is replanned each tick
from the measured state towards the take-off state the touch-down plan chose
(:mod:`bid_wbc.template.replan`, which says where it helps: on the multibody robots most runs
fall with it on).

With a ``terrain`` (:mod:`bid_wbc.template.ground`) every height is measured from the ground
under the foot it concerns instead of the flat ``template.z_floor``, the foot targets move to
footholds and the touch-down must be sensed (``foot_contact`` and ``feet`` given to
:meth:`BidPlanner.step`); the leg's reach and the bounded corrections apply there too.
"""
from __future__ import annotations

import math

import numpy as np

from ..config import TemplateParams
from ..errors import ConfigError, NoPlanError
from ..floats import floats, new_named_tuple as _new
from .clearance import SwingShape, terrain_swing_shape
from .flight import predict_touchdown, touchdown_floats, touchdown_height
from .ground import plan_on_terrain
from .horizontal import CmpNodes
from .output import TemplateOutput
from .phase import Phase, PhaseMachine, other_leg
from .path import planned_path
from .reach import FootReach, within
from .replan import expected_state, push_only, replan_stance, replanning
from .stance import StancePlan, VerticalMemo, plan_stance_floats
from .sole import Sole
from .steering import LEFT, RIGHT, Joystick
from .foot_refs import alternating_refs, two_feet_refs
from .timing import StanceTiming, scheduled


_FLIGHT, _STANCE = Phase.FLIGHT, Phase.STANCE
_KEPT_PLANS = 8
"""Most next touch-down states :meth:`BidPlanner._touchdown_after` keeps (the previews of one
stance tick use two)."""
_KEPT_STATES = 16
"""Most touch-down states :meth:`BidPlanner._plan_flat` keeps plans of (the previews of one
stance tick are two)."""
_KEPT_TARGETS = 32
"""Most plans :meth:`BidPlanner._plan_flat` keeps of one touch-down state, by their targets."""


def _exact_key(target: tuple[float, float]) -> tuple:
    """A target (x, y) [m] as a dict key whose equal keys are the same floats to the bit:
    equal floats other than zeros are; a zero entry adds the signs of both entries."""
    if 0.0 in target:
        x, y = target
        return (x, y, math.copysign(1.0, x), math.copysign(1.0, y))
    return target


class BidPlanner:
    """The BID running template (paper Sec. III) for one robot.

    ``params``: design parameters; ``dt``: control period [s]; ``joystick``: the steering state
    the caller integrates each tick; ``terrain``: a :class:`bid_wbc.terrain.Terrain` to run on
    (None: the flat floor ``template.z_floor``, the paper's template unchanged); ``sole``: the
    robot's :class:`~bid_wbc.template.sole.Sole` (None: a point foot).  On terrain a sole keeps
    its whole footprint on the foothold's support (:meth:`Sole.footholds`) and its swing lifts
    it over the ground along the path (:func:`~bid_wbc.template.clearance.swing_lift`).
    """

    def __init__(self, params: TemplateParams, dt: float, joystick: Joystick,
                 foot_start: np.ndarray | None = None, t0: float = 0.0, terrain=None,
                 sole: Sole | None = None):
        if not dt > 0:
            raise ConfigError("dt", dt, "must be > 0 [s]")
        self.params = params
        self.dt = dt
        self.joystick = joystick
        self.nodes = CmpNodes(params.stance_time, params.cmp_nodes)
        self._verticals = VerticalMemo(params, self.nodes)  # flat floor: see plan_stance
        # flat floor: each stance's T_s from its touch-down speed (template.timing)
        self.timing = StanceTiming(params, self.nodes, self._verticals, dt)
        self.gravity_force = np.array([0.0, 0.0, -params.mass * params.gravity])  # m g (1)
        self._gravity_force = self.gravity_force.tolist()
        leg = LEFT if params.first_stance_leg == "left" else RIGHT
        self.machine = PhaseMachine(dt=dt, stance_time=params.stance_time, next_leg=leg)
        self.stance: StancePlan | None = None
        self.two_feet = params.gait == "two_feet"
        # two-foot hopping: the CoM targets have no sway; the feet stand foot_spacing apart
        self.sway = 0.0 if self.two_feet else params.sway_offset
        if foot_start is None:  # both feet on the floor beside the nominal path
            if self.two_feet:
                centre = np.append(joystick.pos, params.z_floor)
                foot_start = [centre + self._foot_offset(leg) for leg in (LEFT, RIGHT)]
            else:
                foot_start = [np.append(joystick.touchdown_target(0.0, leg, self.sway),
                                        params.z_floor) for leg in (LEFT, RIGHT)]
        self.lift_pos = np.array(foot_start, dtype=float).reshape(2, 3)
        self.lift_time = np.array([t0, t0])
        self._td_target: np.ndarray | None = None
        self._td_of: StancePlan | None = None  # the stance _td_target and _td_velocity are of
        self._td_velocity: np.ndarray | None = None  # planned CoM velocity (2,) at touch-down
        self._expected: tuple[np.ndarray, np.ndarray] | None = None  # replan_stance: see replan
        self.sole = sole if terrain is not None else None
        self.terrain = terrain if self.sole is None else self.sole.footholds(
            terrain, params.obstacle_foothold_margin)
        self._first_ground: float | None = None  # terrain: ground under the next foot [m]
        self._td_height = -np.inf  # terrain: CoM height of the predicted touch-down [m]
        self._plans: dict[tuple, tuple[float, dict]] = {}  # kept plans, see _plan_flat
        self._after: dict[int, tuple] = {}  # kept next touch-down states, see _touchdown_after
        self._target_at: tuple | None = None  # (t_now, the target function), see _target_xy
        self.reach = FootReach.of(params)  # None: the paper's template (no leg to reach with)
        self._offsets: tuple | None = None  # (yaw, its sign, the two feet's offsets)
        self._flat_swings = (SwingShape(0.0), SwingShape(params.swing_height))  # air, floor

    def _foot_offset(self, leg: int) -> np.ndarray:
        """Two-foot gait: offset of the foot of ``leg`` from the stance point, along the
        heading's lateral axis (left positive) [m]."""
        half = 0.5 * self.params.foot_spacing * (1.0 if leg == LEFT else -1.0)
        yaw = self.joystick.yaw
        return np.array((-half * np.sin(yaw), half * np.cos(yaw), 0.0))

    def _foot_offsets(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """:meth:`_foot_offset` of the left and the right leg as floats [m], kept while the
        joystick's yaw stays the same to the bit."""
        yaw = self.joystick.yaw
        sign = math.copysign(1.0, yaw)  # 0.0 and -0.0: equal yaws, offsets of other zeros
        kept = self._offsets
        if kept is None or kept[0] != yaw or kept[1] != sign:
            kept = self._offsets = (yaw, sign, tuple(tuple(self._foot_offset(leg).tolist())
                                                     for leg in (LEFT, RIGHT)))
        return kept[2]

    def _swing_shape(self, leg: int, target: np.ndarray, z_lift: float | None = None
                     ) -> SwingShape:
        """How the swing spline rises (:func:`~bid_wbc.template.swing.swing_values`): lift h
        = ``swing_height`` off the floor (within 1 cm of it), none from the air (a multibody
        robot dropped from its apex), window (0, 1), no bump; on terrain
        :func:`~bid_wbc.template.clearance.terrain_swing_shape`.  ``z_lift``: the height of
        ``lift_pos[leg]`` when the caller has it as a float [m]."""
        if self.terrain is not None:
            return terrain_swing_shape(self.terrain, None if self.sole is None else
                                       self.sole.radius, self.lift_pos[leg], target,
                                       self.params.swing_height)
        if z_lift is None:
            z_lift = self.lift_pos.item(leg, 2)
        on_floor = z_lift <= self.params.z_floor + 0.01
        return self._flat_swings[on_floor]

    def _target(self, t_now: float):
        joystick, sway = self.joystick, self.sway

        def target(t_td: float, leg: int) -> np.ndarray:
            return joystick.touchdown_target(t_td - t_now, leg, sway)
        return target

    def _target_xy(self, t_now: float):
        """:meth:`_target` giving the target as a tuple (x, y) of Python floats [m] (the flat
        floor's plans), kept for the plans of the tick at ``t_now`` [s]."""
        kept = self._target_at
        if kept is not None and kept[0] == t_now:
            return kept[1]
        touchdown_xy, sway = self.joystick.touchdown_xy, self.sway

        def target(t_td: float, leg: int) -> tuple[float, float]:
            return touchdown_xy(t_td - t_now, leg, sway)
        self._target_at = (t_now, target)
        return target

    def _plan(self, leg: int, t_start: float, pos: np.ndarray, vel: np.ndarray,
              t_now: float, z_ground: float | None = None, z_next: float | None = None,
              foot: np.ndarray | None = None, prefer: bool = False,
              prior: np.ndarray | None = None) -> StancePlan:
        if self.terrain is None:
            x, y, z = floats(pos)
            xdot, ydot, zdot = floats(vel)
            return self._plan_flat(leg, t_start, (x, y, z), (xdot, ydot, zdot), t_now, foot)
        reach = None if foot is not None or self.reach is None else \
            self._foothold(leg, pos, vel, None, t_start - t_now, self.params.stance_time)
        near_foot = None if foot is None or self.params.sensed_foot_tolerance is None else \
            self._foothold(leg, pos, vel, foot, 0.0, self.params.stance_time)
        return plan_on_terrain(self.params, self.nodes, self.terrain, leg, t_start, pos, vel,
                               self._target(t_now), z_ground, z_next, foot,
                               float(np.hypot(*self.joystick.vel)), prefer,
                               ahead=self.sole is not None, reach=reach,
                               prior=None if prior is None else (float(prior[0]),
                                                                 float(prior[1])),
                               near_foot=near_foot)

    def _plan_flat(self, leg: int, t_start: float, pos: tuple, vel: tuple,
                   t_now: float, foot: np.ndarray | None = None) -> StancePlan:
        """:func:`plan_stance` on the flat floor from the touch-down state ``pos`` [m], ``vel``
        [m/s] (tuples of three Python floats), reusing an earlier plan of the same inputs.

        ``plan_stance`` is a pure function of ``(leg, t_start, pos, vel)`` and of the one
        target it asks ``target_fn`` for, at the plan's next touch-down (the same time for the
        same inputs): a kept plan of the same ``(leg, t_start [s], pos [m], vel [m/s])`` and
        heading (the reach is in its frame) to the bit is returned when that target is one it
        was planned for, to the bit (``params`` and ``nodes`` are the planner's, fixed; a target
        is kept by :func:`_exact_key`, which tells 0.0 from -0.0); a plan at a sensed ``foot``
        is not kept, nor one from a state with a zero entry.  The stance previews hit (the
        joystick's target at the next touch-down moves by round-off from tick to tick, and
        often back; hopping in place at the origin, it stays (0.0, 0.0)); a flight replan never
        does, so flight ticks plan without the bookkeeping.
        """
        target_fn = self._target_xy(t_now)
        timing = self.timing
        params, nodes, memo = timing.base if timing.fixed else timing.for_velocity(vel)
        foothold = None if foot is None and self.reach is None else \
            self._foothold(leg, pos, vel, foot, t_start - t_now, params.stance_time)
        if self.machine.phase is not _STANCE or foot is not None \
                or 0.0 in pos or 0.0 in vel:
            return plan_stance_floats(params, nodes, leg, t_start, pos, vel, target_fn,
                                      foothold=foothold, memo=memo)
        joystick = self.joystick
        key = (leg, t_start, pos, vel, joystick.yaw, joystick.yaw_rate)
        kept = self._plans.get(key)
        if kept is None:
            plan = plan_stance_floats(params, nodes, leg, t_start, pos, vel, target_fn,
                                      foothold=foothold, memo=memo)
            # the target plan_stance asked for (a foothold may have moved the plan's)
            target = tuple(plan.target_next.tolist()) if foothold is None else \
                target_fn(plan.t_next_touchdown, 1 - leg)
            if len(self._plans) >= _KEPT_STATES:
                self._plans.clear()
            self._plans[key] = (plan.t_next_touchdown, {_exact_key(target): plan})
            return plan
        # the same inputs plan the same next touch-down time: its target, asked once
        t_next, by_target = kept
        target = target_fn(t_next, 1 - leg)
        target_key = _exact_key(target)
        plan = by_target.get(target_key)
        if plan is None:
            plan = plan_stance_floats(params, nodes, leg, t_start, pos, vel, target_fn,
                                      foothold=foothold, memo=memo, target=target)
            if len(by_target) >= _KEPT_TARGETS:
                by_target.clear()
            by_target[target_key] = plan
        return plan

    def _foothold(self, leg: int, pos: np.ndarray, vel: np.ndarray,
                  foot: np.ndarray | None, horizon: float, stance_time: float):
        """Where a stance of ``leg`` from the touch-down state ``pos``, ``vel`` must have its
        mean CMP: within ``sensed_foot_tolerance`` [m] of the sensed ``foot`` (at a touch-down:
        a foot that landed off its target moves the plan's CMP to it, not the QP's force to the
        plan; a small miss is left to the QP's centre of pressure), within the leg's reach
        (``reach_*``), or anywhere (None: the paper)."""
        if foot is not None:
            return within(np.asarray(foot[:2], dtype=float), self.params.sensed_foot_tolerance)
        if self.reach is None:
            return None
        yaw = self.joystick.yaw + self.joystick.yaw_rate * horizon  # the heading at touch-down
        return self.reach.foothold(leg, pos, vel, yaw, stance_time)

    def _next_after(self, plan: StancePlan, t_now: float) -> StancePlan:
        pos, vel = self._touchdown_after(plan)
        if self.terrain is None:  # the flat floor: _plan's first case
            return self._plan_flat(1 - plan.leg, plan.t_next_touchdown, pos, vel, t_now)
        pos, vel = np.array(pos), np.array(vel)
        if plan.ground is None:
            return self._plan(other_leg(plan.leg), plan.t_next_touchdown, pos, vel, t_now,
                              prior=plan.foot)
        return self._plan(other_leg(plan.leg), plan.t_next_touchdown, pos, vel, t_now,
                          plan.ground.next, prior=plan.foot)

    def _touchdown_after(self, plan: StancePlan) -> tuple[tuple, tuple]:
        """:meth:`StancePlan.next_touchdown_floats` of ``plan``; in stance, kept for the plans
        the previews use again at every tick (the current stance, the first preview)."""
        if self.machine.phase is not _STANCE:
            return plan.next_touchdown_floats(self.params.gravity)
        kept = self._after.get(id(plan))
        if kept is None or kept[0] is not plan:
            if len(self._after) >= _KEPT_PLANS:
                self._after.clear()
            kept = self._after[id(plan)] = (plan,
                                            *plan.next_touchdown_floats(self.params.gravity))
        return kept[1], kept[2]

    def _replan_flight_on_terrain(self, t: float, com_pos: np.ndarray,
                                  com_vel: np.ndarray) -> StancePlan:
        """The flight-tick replan on terrain: the touch-down (3)-(7) is predicted for the ground
        under the next foot target, which the plan of that stance gives; iterate to agreement."""
        p = self.params
        ground = self._first_ground
        if ground is None:
            ground = self.terrain.foothold(float(com_pos[0]), float(com_pos[1]))[2]
        for attempt in range(4):  # the last attempts keep the foot on the predicted ground
            td = predict_touchdown(com_pos, com_vel, ground, p.touchdown_height, p.apex_td_min,
                                   p.gravity)
            if attempt == 0:
                self._absorb(td.vel)
                self._follow(td.pos, td.dt_touchdown, self.machine.next_leg)
            first = self._plan(self.machine.next_leg, t + td.dt_touchdown, td.pos, td.vel, t,
                               ground, prefer=attempt >= 2,
                               prior=self.lift_pos[other_leg(self.machine.next_leg)])
            if first.foot[2] == ground:
                break
            ground = float(first.foot[2])
        self._first_ground = ground
        self._td_height = ground + td.dz_touchdown
        return first

    def replan_flight(self, t: float, com_pos: np.ndarray,
                      com_vel: np.ndarray) -> tuple[StancePlan, StancePlan]:
        """The flight-tick replan (Sec. III-F): predict the touch-down from the current state
        (3)-(7), plan the next stance, predict its take-off and flight, plan the one after."""
        if self.terrain is not None:
            first = self._replan_flight_on_terrain(t, com_pos, com_vel)
            return first, self._next_after(first, t)
        return self._replan_flat(t, floats(com_pos), floats(com_vel))

    def _replan_flat(self, t: float, com_pos, com_vel,
                     dz_td: float | None = None) -> tuple[StancePlan, StancePlan]:
        """:meth:`replan_flight` on the flat floor from the CoM state as floats (three each,
        [m], [m/s]); ``dz_td``: its touch-down height (7) [m] when the caller has it."""
        p = self.params
        dt_td, pos_td, vel_td, dz_td = touchdown_floats(
            com_pos, com_vel, p.z_floor, p.touchdown_height, p.apex_td_min,
            p.gravity, dz_td)  # predict_touchdown on floats
        self._td_height = p.z_floor + dz_td
        if p.velocity_error_max is not None:
            self._absorb(np.array(vel_td))
        if p.path_error_max is not None:
            self._follow(np.array(pos_td), dt_td, self.machine.next_leg)
        first = self._plan_flat(self.machine.next_leg, t + dt_td, pos_td, vel_td, t)
        pos_td, vel_td = first.next_touchdown_floats(p.gravity)  # _next_after(first, t)
        return first, self._plan_flat(1 - first.leg, first.t_next_touchdown, pos_td, vel_td, t)

    def _landing_speed(self, com_vel: tuple) -> float:
        """The swing foot's downward speed at touch-down [m/s]: ``swing_landing_speed`` on
        terrain; on the flat floor ``flat_landing_speed``, or with a
        ``flat_landing_speed_schedule`` its value at the CoM's horizontal speed (``com_vel``:
        three Python floats [m/s])."""
        p = self.params
        if self.terrain is not None:
            return p.swing_landing_speed
        if p.flat_landing_speed_schedule is None:
            return p.flat_landing_speed
        return scheduled(p.flat_landing_speed_schedule, math.hypot(com_vel[0], com_vel[1]))

    def _absorb(self, vel_td: np.ndarray) -> None:
        """With ``velocity_error_max``, a touch-down velocity ``vel_td`` [m/s] that differs from
        the one the last stance planned by more than it moves the shaped command by the excess
        (:meth:`~bid_wbc.template.steering.Joystick.absorb`), once."""
        limit = self.params.velocity_error_max
        if limit is not None and self._td_velocity is not None and self.joystick.shaped:
            self._td_velocity = self._td_velocity + self.joystick.absorb(
                np.asarray(vel_td[:2]) - self._td_velocity, limit)

    def _follow(self, com_xy: np.ndarray, horizon: float, leg: int) -> None:
        """With ``path_error_max``, the joystick's path follows a CoM pushed off it
        (:meth:`~bid_wbc.template.steering.Joystick.follow`)."""
        if self.params.path_error_max is not None:
            self.joystick.follow(com_xy, horizon, leg, self.sway, self.params.path_error_max)

    def step(self, t: float, com_pos: np.ndarray, com_vel: np.ndarray,
             foot_contact: np.ndarray | None = None,
             feet: np.ndarray | None = None) -> TemplateOutput:
        """Plan the tick starting at time ``t`` [s] from the measured CoM state.

        ``foot_contact`` (2,) bool: sensed contacts (multibody robots).  When given, the flight
        ends when the next stance foot (either foot with ``gait = "two_feet"``) touches the
        ground after at least ``min_flight_time`` of flight; when None, when the CoM falls below
        the touch-down height (the paper's event, Sec. III-A).  ``feet`` (2, 3): measured foot
        positions [m]; a swing spline starts where its foot lifted off (default: where the
        template put it).

        Raises :class:`NoPlanError` when no plan exists from this state.
        """
        p = self.params
        machine = self.machine
        pos_floats, vel_floats = floats(com_pos), floats(com_vel)
        z, zdot = pos_floats[2], vel_floats[2]
        terrain = self.terrain
        if terrain is not None and (foot_contact is None or feet is None):
            raise ConfigError("terrain", terrain.kind, "the template on terrain needs the sensed "
                              "contacts and measured feet (foot_contact, feet)")
        z_floor = p.z_floor if terrain is None else \
            terrain.height(float(com_pos[0]), float(com_pos[1]))
        if not z > z_floor:
            raise NoPlanError(f"CoM at z = {z:.4g} m is at or below the floor z = {z_floor:g} m",
                              {"com_pos": np.array(com_pos), "com_vel": np.array(com_vel)})
        two_feet = self.two_feet
        dz_td = None  # Delta z_TD (7) of this state, on the flat floor's flight ticks
        if machine.stance_over():
            for leg in ((LEFT, RIGHT) if two_feet else (self.stance.leg,)):
                if feet is not None:
                    self.lift_pos[leg] = feet[leg]
                elif two_feet:
                    self.lift_pos[leg] = self.stance.foot + self._foot_offset(leg)
                else:
                    self.lift_pos[leg] = self.stance.foot
                self.lift_time[leg] = t
            machine.start_flight()
            self.stance = None
        if machine.phase is _FLIGHT:
            if foot_contact is None:
                dz_td = touchdown_height(z, zdot, p.z_floor, p.touchdown_height, p.apex_td_min,
                                         p.gravity)
                touched = machine.touches_down(z, zdot, p.z_floor + dz_td)
            else:
                sensed = (foot_contact[LEFT] or foot_contact[RIGHT]) if two_feet \
                    else foot_contact[machine.next_leg]
                touched = bool(sensed) and machine.t_flight >= p.min_flight_time - 1e-9 * self.dt
                if terrain is not None and zdot >= 0.0:
                    touched = False  # on terrain: a foot that brushes a rim on the way up
            if touched:
                machine.start_stance()
                if terrain is None:
                    self._absorb(com_vel)
                    self._follow(com_pos, 0.0, machine.next_leg)
                    sensed = feet[machine.next_leg] if (p.sensed_foot_tolerance is not None
                                                        and feet is not None
                                                        and not two_feet) else None
                    self.stance = self._plan(machine.next_leg, t, com_pos, com_vel, t,
                                             foot=sensed)
                else:  # the stance stands where its foot (two feet: their middle) touched
                    self._absorb(com_vel)
                    self._follow(com_pos, 0.0, machine.next_leg)
                    foot = np.mean(feet, axis=0) if two_feet else feet[machine.next_leg]
                    self.stance = self._plan(machine.next_leg, t, com_pos, com_vel, t,
                                             foot=np.asarray(foot, float))
                    self._first_ground = None
                machine.stance_time = self.stance.stance_time  # T_s of this stance (its plan's)

        phase = machine.phase
        if phase is _STANCE:
            t_s = machine.t_stance
            replan = p.replan_stance and replanning(t_s, machine.stance_time, self.dt)
            if replan:
                self.stance = replan_stance(self.stance, t_s, com_pos, com_vel, self._expected)
            stance = self.stance
            t_end = min(t_s + self.dt, machine.stance_time)
            if p.replan_stance:
                acc = stance.mean_com_acceleration(t_s, t_end, self.dt)
                self._expected = expected_state(com_pos, com_vel, acc, self.dt)
                f_com = push_only(p.mass * acc, self.gravity_force)
                f_leg = f_com - self.gravity_force  # (1)
            else:  # m acc and F_CoM - m g (1) entry by entry: the array expressions' numbers
                ax, ay, az = stance.mean_com_acceleration_xyz(t_s, t_end, self.dt)
                mass, (gx, gy, gz) = p.mass, self._gravity_force
                fx, fy, fz = mass * ax, mass * ay, mass * az
                f_com = np.array((fx, fy, fz))
                f_leg = np.array((fx - gx, fy - gy, fz - gz))
            first = self._next_after(stance, t)
            second = self._next_after(first, t)
        else:
            stance = None
            first, second = self.replan_flight(t, com_pos, com_vel) if terrain is not None \
                else self._replan_flat(t, pos_floats, vel_floats, dz_td)
            # no leg force in flight: F_CoM = m g, F_leg = F_CoM - m g = 0 (1)
            f_com, f_leg = self.gravity_force.copy(), np.zeros(3)

        lifts, lift_time = self.lift_pos.tolist(), self.lift_time.tolist()
        if two_feet:
            foot_refs, foot_vel, foot_acc = two_feet_refs(
                stance, first, self._foot_offsets(), lifts, lift_time, t, self._swing_shape)
            stance_legs = (LEFT, RIGHT) if stance is not None else ()
        else:
            # late: no contact where the touch-down was planned (lower ground, a swing foot
            # that lags); early (terrain): the landing foot no further below the CoM than its
            # touch-down length and the margin
            late = self._td_height - z if feet is not None and stance is None \
                and z < self._td_height else None
            margin = None if terrain is None or stance is not None else p.landing_leg_margin
            low = None if margin is None else z - p.touchdown_height - margin
            foot_refs, foot_vel, foot_acc = alternating_refs(
                stance, (first, second), lifts, lift_time, t, self._swing_shape,
                self._landing_speed(vel_floats), late, low, zdot, p.gravity)
            stance_legs = (stance.leg,) if stance is not None else ()
        if stance is not None:
            if self._td_of is not stance:  # its next touch-down state, kept by _next_after
                pos_td, vel_td = self._touchdown_after(stance)
                self._td_target, self._td_velocity = np.array(pos_td), np.array(vel_td[:2])
                self._td_of = stance
            td_target = self._td_target
        elif self._td_target is not None:
            td_target = self._td_target
        else:  # the first flight: no stance has planned a touch-down yet
            td_target = first.coeffs[:, 0].copy()

        foot_targets = np.array((first.foot, second.foot))
        if phase is _STANCE:
            leg, t_stance, t_flight = machine.next_leg, t_s, machine.t_flight
        else:
            leg, t_stance, t_flight = -1, machine.t_stance, machine.t_flight
        out = _new(TemplateOutput, (  # TemplateOutput(...), the fields in their order
            phase, leg, t_stance, t_flight, f_com, f_leg, foot_targets, (first.leg, second.leg),
            foot_refs, stance, (first, second), foot_vel, foot_acc, stance_legs, td_target))
        machine.advance()
        return out

    def planned_path(self, out: TemplateOutput, t: float, com_pos: np.ndarray,
                     com_vel: np.ndarray, points_per_segment: int = 8) -> np.ndarray:
        """The planned CoM path of this tick for drawing (:func:`planned_path`)."""
        return planned_path(out, t, com_pos, com_vel, self.params.gravity, points_per_segment)
