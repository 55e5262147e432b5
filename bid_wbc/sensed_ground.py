"""The BID template on the ground its feet sense: a blind floor change on a multibody robot.

The flat-floor template measures every height from ``template.z_floor``.  When the floor is
somewhere else (a floor change the template is not told of, ``Faults.floor_height``), each
stance would be planned too high or too low by the change.  :class:`SensedGroundTemplate` wraps
a :class:`~bid_wbc.templates.BidTemplate` and moves the template's floor to the ground its feet
meet: in flight, when the foot of the next stance (either foot with ``gait = "two_feet"``)
touches the ground at a sole height more than :data:`GROUND_TOLERANCE` from the current ground,
that height is the ground from then on (``ground`` [m], z_floor at first).  The planner runs
unchanged on heights measured from it (the CoM and the feet it is given are ``ground -
z_floor`` lower, the foot targets, references and the planned touch-down it returns as much
higher), so its tuned flat-floor rules all hold on the new floor: the next stance plans the
design apex and touch-down heights above it, the feet swing to it.

Two rules are added.  The terrain planner's (:mod:`bid_wbc.template.ground`): a contact of the
next foot in flight while the CoM still rises is no touch-down (a raised floor met early, right
after take-off); the ground moves at once, so the swing foot lifts off it again towards its
target on the new floor, and the stance starts when it meets it with the CoM descending.  And
a lower floor is met late: the planner's foot reaches down with the falling CoM until it
touches (its late touch-down rule); its reference gets the derivatives of that motion here too
(:meth:`SensedGroundTemplate._reaching`), or the foot lags it by 0.13 m.  Until the ground
moves or a touch-down is late, a run is the template's own, bit for bit.
"""
from __future__ import annotations

import numpy as np

from .template.flight import touchdown_height
from .template.phase import Phase
from .template.steering import LEFT, RIGHT

GROUND_TOLERANCE = 0.02
"""A sensed sole height within this of the current ground leaves it where it is [m] (the feet
sink a fraction of a millimetre into MuJoCo's floor)."""


class SensedGroundTemplate:
    """A :class:`~bid_wbc.templates.BidTemplate` whose floor is the ground its feet touch
    (module docstring); ``z_floor`` [m]: the template's ``z_floor``.

    Attributes:
        ground: the ground the template plans on now [m] (world z).
        changes: (time [s], ground [m]) of each move of the ground.
    """

    def __init__(self, template, z_floor: float, tolerance: float = GROUND_TOLERANCE):
        self.template = template
        self.planner = template.planner
        self.joystick = template.joystick
        self.z_floor = float(z_floor)
        self.tolerance = float(tolerance)
        self.ground = self.z_floor
        self.changes: list[tuple[float, float]] = []

    @property
    def initial_feet(self) -> np.ndarray:
        return self.template.initial_feet

    @property
    def offset(self) -> float:
        """How far the ground is above the template's z_floor [m]."""
        return self.ground - self.z_floor

    def step(self, t: float, state):
        """Plan the tick at ``t`` [s] from ``state`` (a :class:`~bid_wbc.estimation.RobotState`
        with ``feet`` and ``foot_contact``) on the sensed ground; a TemplateCommand in world
        heights."""
        contact = state.foot_contact
        machine = self.planner.machine
        if machine.phase is Phase.FLIGHT and contact is not None and state.feet is not None:
            legs = (LEFT, RIGHT) if self.planner.two_feet else (machine.next_leg,)
            touching = [leg for leg in legs if contact[leg]]
            for leg in touching:
                sole = float(state.feet[leg, 2])
                if abs(sole - self.ground) > self.tolerance:
                    self.ground = sole
                    self.changes.append((t, sole))
            if touching and state.com_vel[2] >= 0.0:
                contact = np.array(contact, dtype=bool)
                contact[touching] = False  # the CoM still rises: no touch-down yet
        shifted = self._shifted(state, contact)
        command = self.template.step(t, shifted)
        if command.phase == Phase.FLIGHT and not self.planner.two_feet:
            command = self._reaching(command, shifted)
        return self._lifted(command)

    def _reaching(self, command, state):
        """The planner's late touch-down rule moves the next foot's reference down with the
        falling CoM (by the CoM's distance below the predicted touch-down height) but keeps
        the swing spline's velocity and acceleration; the QP's swing PD (900 / s^2, 60 / s)
        then lags a foot reaching down at 2 m/s by 0.13 m, and the CoM lands that much lower.
        Here the reference gets the CoM's vertical velocity [m/s] and -g [m/s^2] added, the
        derivatives of that distance."""
        p = self.planner.params
        z, zdot = float(state.com_pos[2]), float(state.com_vel[2])
        td_height = p.z_floor + touchdown_height(z, zdot, p.z_floor, p.touchdown_height,
                                                 p.apex_td_min, p.gravity)
        if not z < td_height:
            return command
        leg = command.target_legs[0]
        vel = np.array(command.foot_vel, dtype=float)
        acc = np.array(command.foot_acc, dtype=float)
        vel[leg, 2] += zdot
        acc[leg, 2] -= p.gravity
        return command._replace(foot_vel=vel, foot_acc=acc)

    def planned_path(self, command, t: float, state, points_per_segment: int) -> np.ndarray:
        """The planned CoM path (5 * points_per_segment, 3) [m], world heights."""
        path = self.template.planned_path(command, t, self._shifted(state, state.foot_contact),
                                          points_per_segment)
        path[:, 2] += self.offset
        return path

    def _shifted(self, state, contact):
        """``state`` with heights measured from the ground (z_floor there)."""
        dz = self.offset
        if dz == 0.0:
            return state._replace(foot_contact=contact)
        com = np.array(state.com_pos, dtype=float)
        com[2] -= dz
        feet = np.array(state.feet, dtype=float)
        feet[:, 2] -= dz
        return state._replace(com_pos=com, feet=feet, foot_contact=contact)

    def _lifted(self, command):
        """``command``'s heights back in the world (the ground's offset added)."""
        dz = self.offset
        if dz == 0.0:
            return command
        targets = np.array(command.foot_targets, dtype=float)
        refs = np.array(command.foot_refs, dtype=float)
        td = np.array(command.com_td_target, dtype=float)
        targets[:, 2] += dz
        refs[:, 2] += dz
        td[2] += dz
        return command._replace(foot_targets=targets, foot_refs=refs, com_td_target=td)
