"""Stance replanning (paper Sec. III-F, an option: ``template.replan_stance``).

The touch-down plan (8)-(27) fixes the stance polynomials over t_s in [0, T_s] and, with them,
the take-off state: position, velocity and zero leg force at t_s = T_s (zddot(T_s) = -g (8),
chiddot(T_s) = 0 (19)); the vertical take-off state gives the desired apex (15) and the flight
time T_f, the horizontal one the next touch-down position (18) with the focused CMP (27).  A
replan at time t_s keeps those take-off conditions and the polynomial family, and starts from
the measured CoM state instead of the touch-down state:

    sigma(t_s) = sigma_meas, sigmadot(t_s) = sigmadot_meas,
    sigma(T_s) = sigma_TO, sigmadot(T_s) = sigmadot_TO, sigmaddot(T_s) = sigmaddot_TO,

five linear conditions for sigma in {x, y, z}.  The vertical polynomial stays a quartic (p5 = 0,
five coefficients: the replan is unique) and the horizontal ones keep the p5 that the focusing
(27) chose at touch-down (p5 is the rescaled free parameter p~_chi of (20); the other five
coefficients follow).  So the replanned polynomial is the current one plus a quartic correction
with a triple root at T_s (which leaves the take-off position, velocity and acceleration as they
were):

    delta(t_s) = (t_s - T_s)^3 (a + b (t_s - T_s)),
    a = -(e_v + 4 e_p / r) / r^2,  b = -(3 e_p + r e_v) / r^4,

with the remaining stance time r = T_s - t_s and the errors e_p, e_v of the measured state
against the state the current plan leads to (:func:`replan_stance`).  Unperturbed the errors vanish and the replan returns the plan: the
same CoM path.  The correction's acceleration at t_s, -12 e_p / r^2 - 6 e_v / r, is a feedback
whose gains grow without bound as r -> 0.  The replan is therefore frozen in the last part of the
stance, r <= max(:data:`FREEZE_FRACTION` T_s, :data:`FREEZE_MIN_TICKS` dt), which then plays the
last replanned plan back as feed-forward:

* with one control tick dt between replans the sampled loop is stable only while
  12 dt^2 / r^2 and 6 dt / r stay well below 2, i.e. for r of a few ticks or more;
* the point-foot projection (29) (and the point mass's QP) applies only the component of the
  desired force along the leg, so a horizontal correction that moves the CMP off the placed
  foot is mostly lost, its error stays and the growing gains turn it into force peaks at the
  end of the stance.  Freezing the last 10 % (15 ms, gains 12 / r^2 = 5e4 1/s^2 and
  6 / r = 400 1/s at the paper's T_s) keeps the peak leg forces of steady unperturbed running
  at 1-5 m/s within 1 % of the feed-forward ones (with the last 5 ticks only: 75 % higher at
  5 m/s).  With a point foot the horizontal take-off state is set by the leg's direction, not
  by the plan, so there replanning mainly corrects the vertical motion; with a foot that can
  move the CMP (tracker ``direct``) it reaches the planned take-off in x, y and z.  On the
  multibody robots the whole-body QP (friction, torso task) does not apply the horizontal
  corrections either, the plan keeps absorbing what was not applied and the demand grows
  until the robot falls (``bolt``, ``biped3d_point``, ``biped3d_hop``; ``biped3d`` runs).

The leg can only push: a replan may ask for a vertical leg force below zero (the CoM above or
faster upwards than its plan); that tick's leg force is then zero (:func:`push_only`) and the
next tick replans from where the CoM went.
"""
from __future__ import annotations

import numpy as np

from .stance import StancePlan

FREEZE_FRACTION = 0.1
"""Part of the stance at its end without replanning (the gains 12 / r^2, 6 / r blow up)."""
FREEZE_MIN_TICKS = 5
"""Fewest ticks at the end of the stance without replanning (stability of the sampled loop)."""


def replanning(t_s: float, stance_time: float, dt: float) -> bool:
    """Whether the tick starting at ``t_s`` [s] replans: after the touch-down tick (whose plan is
    made from the measured state anyway) and before the frozen end of the stance, the last
    max(FREEZE_FRACTION T_s, FREEZE_MIN_TICKS dt) of it (module docstring)."""
    frozen = max(FREEZE_FRACTION * stance_time, FREEZE_MIN_TICKS * dt)
    return t_s > 0.5 * dt and stance_time - t_s > frozen + 0.5 * dt


def correction(t_s: float, stance_time: float, e_pos: np.ndarray,
               e_vel: np.ndarray) -> np.ndarray:
    """Coefficients (3, 6) in t_s of delta = (t_s - T_s)^3 (a + b (t_s - T_s)) per axis.

    delta(t_s) = ``e_pos`` (3,) [m], deltadot(t_s) = ``e_vel`` (3,) [m/s], and delta, deltadot,
    deltaddot vanish at T_s = ``stance_time`` [s].
    """
    T = stance_time
    r = T - t_s
    a = -(e_vel + 4.0 * e_pos / r) / r**2
    b = -(3.0 * e_pos + r * e_vel) / r**4
    # (t - T)^3 and (t - T)^4 in the monomials [1, t, ..., t^5] of (2)
    cube = np.array((-T**3, 3.0 * T**2, -3.0 * T, 1.0, 0.0, 0.0))
    fourth = np.array((T**4, -4.0 * T**3, 6.0 * T**2, -4.0 * T, 1.0, 0.0))
    return np.outer(a, cube) + np.outer(b, fourth)


def expected_state(com_pos: np.ndarray, com_vel: np.ndarray, acc_mean: np.ndarray,
                   dt: float) -> tuple[np.ndarray, np.ndarray]:
    """CoM position [m] and velocity [m/s] (3,) at the end of a tick of ``dt`` [s] from the
    measured state when the plant follows the plan's tick-mean acceleration ``acc_mean`` (3,)
    [m/s^2] exactly (constant over the tick)."""
    return com_pos + com_vel * dt + 0.5 * dt * dt * acc_mean, com_vel + dt * acc_mean


def replan_stance(plan: StancePlan, t_s: float, com_pos: np.ndarray, com_vel: np.ndarray,
                  expected: tuple[np.ndarray, np.ndarray]) -> StancePlan:
    """The rest of the stance replanned from the measured CoM state (3,) [m], [m/s] at time in
    stance ``t_s`` [s], with the plan's take-off conditions (module docstring).

    ``expected``: the state the last tick's plan command leads to (:func:`expected_state`); the
    errors e_p, e_v are the measured state minus that one.  A plant that applies the tick-mean
    accelerations exactly ends each tick with the plan's velocity but, in position, the
    trapezoid rule of it, dt^2 / 12 (sigmaddot(t_s) - sigmaddot(0)) away from the polynomial
    (micrometres, and zero again at take-off where the acceleration is back at its touch-down
    value): measuring the error against the expected state keeps that offset of the
    discretisation out of the replan, so an unperturbed replanned stance is the feed-forward
    one.  Only the polynomials change: the foot (already placed), the take-off state, T_f and the
    next touch-down target stay the touch-down plan's, so the previewed stances do too.
    """
    e_pos = np.asarray(com_pos, dtype=float) - expected[0]
    e_vel = np.asarray(com_vel, dtype=float) - expected[1]
    return plan._replace(coeffs=plan.coeffs + correction(t_s, plan.stance_time, e_pos, e_vel))


def push_only(f_com: np.ndarray, gravity_force: np.ndarray) -> np.ndarray:
    """CoM force (3,) [N] with the leg force F_leg = F_CoM - m g (1) set to zero when its
    vertical component is negative (the leg cannot pull)."""
    if f_com[2] - gravity_force[2] < 0.0:
        return gravity_force.copy()
    return f_com
