"""The feet's references of one template tick: a stance foot held where its plan puts it, a
swing foot on its spline (:mod:`bid_wbc.template.swing`) from where it lifted off to its next
foot target, as three (2, 3) arrays (left, right): position [m], velocity [m/s] and acceleration
[m/s^2].

The entries are computed on Python floats, each array made at once from them (the same numbers
as the per-entry array expressions, :mod:`bid_wbc.floats`).
"""
from __future__ import annotations

import numpy as np

from .steering import LEFT, RIGHT
from .swing import swing_values

REST = (0.0, 0.0, 0.0)
"""Velocity and acceleration of a foot at rest (x, y, z)."""


def two_feet_refs(stance, first, offsets, lifts: list, lift_time: list, t: float, swing_shape
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two-foot hopping: both feet at their ``offsets`` ((x, y, z) [m] per leg) from the
    stance point, the current ``stance``'s foot (held) or in flight the ``first`` upcoming
    plan's (on the swing splines landing at its start).  ``lifts``: the lift-off positions
    ((x, y, z) [m] per leg), ``lift_time`` their times [s], ``t`` now [s];
    ``swing_shape(leg, target, z_lift)``: the :class:`~bid_wbc.template.clearance.SwingShape`
    of a swing (lift h [m], window, obstacle bump [m] and its peak)."""
    x, y, z = (first.foot if stance is None else stance.foot).tolist()
    targets = [(x + dx, y + dy, z + dz) for dx, dy, dz in offsets]  # foot + offset per entry
    if stance is not None:
        return np.array(targets), np.zeros((2, 3)), np.zeros((2, 3))
    refs, vels, accs = [], [], []
    for leg in (LEFT, RIGHT):
        lift = lifts[leg]
        ref, vel, acc = swing_values(lift, targets[leg], lift_time[leg], first.t_start, t,
                                     swing_shape(leg, first.foot, lift[2])[0])
        refs.append(ref)
        vels.append(REST if vel is None else vel)
        accs.append(REST if acc is None else acc)
    return np.array(refs), np.array(vels), np.array(accs)


def alternating_refs(stance, plans, lifts: list, lift_time: list, t: float, swing_shape,
                     landing_speed: float = 0.0, late: float | None = None,
                     low: float | None = None, zdot: float = 0.0, gravity: float = 0.0
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One foot at a time: the ``stance`` foot held (None in flight), each other leg's foot
    on its swing spline to its plan's foot among the two upcoming ``plans`` (of the two legs;
    a stance's second plan is of its own leg).  ``lifts``, ``lift_time``, ``t``,
    ``swing_shape``: as for :func:`two_feet_refs`; ``landing_speed`` [m/s]: the swing's
    landing term (terrain).

    In flight, the landing foot of the first plan: ``late`` [m] (the CoM that far below the
    touch-down height it was planned at and no contact yet) lowers it by that much, so that
    the leg keeps its touch-down length; ``low`` [m] (the lowest a landing foot may be below
    the falling CoM) holds it there, moving with the CoM's ``zdot`` [m/s] and ``-gravity``
    [m/s^2]."""
    refs, vels, accs = [None, None], [REST, REST], [REST, REST]
    first = plans[0]
    for plan in plans:
        leg = plan.leg
        if stance is not None and leg == stance.leg:
            continue
        lift = lifts[leg]
        height, window, bump, peak = swing_shape(leg, plan.foot, lift[2])
        refs[leg], vel, acc = swing_values(  # a plan's foot: a float64 array
            lift, plan.foot.tolist(), lift_time[leg], plan.t_start, t, height, landing_speed,
            window, bump, peak)
        if vel is not None:  # else the foot rests: zero velocity and acceleration
            vels[leg], accs[leg] = vel, acc
        if stance is None and plan is first:
            if late is not None:
                x, y, z_foot = refs[leg]
                refs[leg] = (x, y, z_foot - late)
            if low is not None:
                x, y, z_foot = refs[leg]
                if z_foot < low:
                    refs[leg] = (x, y, low)
                    vels[leg] = (vels[leg][0], vels[leg][1], zdot)
                    accs[leg] = (accs[leg][0], accs[leg][1], -gravity)
    if stance is not None:
        refs[stance.leg] = stance.foot.tolist()
    return np.array(refs), np.array(vels), np.array(accs)
