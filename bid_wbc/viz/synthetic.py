"""A synthetic but physically plausible running log, for viewer tests and previews.

Not the BID controller: a point mass (m, g) alternates exact ballistic flights (integrated
exactly at dt) and stances of fixed duration T_s with a half-sine leg force whose vertical
impulse returns the touch-down vertical speed reversed and whose horizontal impulse turns the
CoM velocity to the joystick's command.  Feet alternate left/right, placed beside the nominal
path under the mid-stance CoM; swing feet fly along a lifted line to their next target.  Every
key of the closed-loop log is present (``com_plan`` = the CoM's actual future over the current
phase, the next two flights and the second stance).
"""
from __future__ import annotations

import numpy as np


def synthetic_log(duration: float = 2.0, dt: float = 1e-3, *, mass: float = 50.0,
                  gravity: float = 9.81, speed: float = 2.0, yaw_rate: float = 0.2,
                  apex_height: float = 1.1, touchdown_height: float = 1.0,
                  stance_time: float = 0.15, foot_offset: float = 0.1,
                  swing_height: float = 0.12, plan_points: int = 12) -> dict:
    """Log dict (see :mod:`bid_wbc.viz.logio`) of ``duration`` [s] at ``dt`` [s]."""
    g_vec = np.array([0.0, 0.0, -gravity])
    vz_td = np.sqrt(2.0 * gravity * (apex_height - touchdown_height))
    n_sim = int(round((duration + 2.0) / dt)) + 1          # simulate past the end for previews
    t = np.arange(n_sim) * dt

    # joystick: heading-frame velocity (speed, 0), constant yaw rate, integrated exactly
    yaw = yaw_rate * t
    if abs(yaw_rate) > 1e-12:
        jx, jy = speed / yaw_rate * np.sin(yaw), speed / yaw_rate * (1.0 - np.cos(yaw))
    else:
        jx, jy = speed * t, np.zeros_like(t)
    joystick_pos = np.stack([jx, jy], axis=1)

    com = np.zeros((n_sim, 3))
    vel = np.zeros((n_sim, 3))
    f_leg = np.zeros((n_sim, 3))
    stance_leg = -np.ones(n_sim, dtype=int)
    p = np.array([0.0, 0.0, apex_height])
    v = np.array([speed, 0.0, 0.0])
    leg, t_stance, impulse = 0, -1.0, None     # t_stance < 0: flight
    touchdowns = []                            # (tick, leg, foot position)
    for k in range(n_sim):
        com[k], vel[k] = p, v
        if t_stance < 0.0 and p[2] <= touchdown_height and v[2] < 0.0:
            t_stance = 0.0
            v_des = speed * np.array([np.cos(yaw[k] + yaw_rate * stance_time),
                                      np.sin(yaw[k] + yaw_rate * stance_time), 0.0])
            # half-sine force a(t) = A sin(pi t / T_s): integral A * 2 T_s / pi
            impulse = mass * (np.r_[v_des[:2] - v[:2], -v[2] + vz_td] + np.r_[0.0, 0.0, gravity * stance_time])
            mid = p[:2] + 0.5 * stance_time * v[:2]
            lateral = np.array([-np.sin(yaw[k]), np.cos(yaw[k])]) * (foot_offset if leg == 0 else -foot_offset)
            touchdowns.append((k, leg, np.r_[mid + lateral, 0.0]))
        if t_stance >= 0.0:
            # mean force of the tick (exact integral of the half sine over [t_s, t_s + dt])
            a, b = t_stance, min(t_stance + dt, stance_time)
            shape = (np.cos(np.pi * a / stance_time) - np.cos(np.pi * b / stance_time)) / 2.0 / dt
            force = impulse * shape
            stance_leg[k] = leg
        else:
            force = np.zeros(3)
        f_leg[k] = force
        acc = force / mass + g_vec
        p = p + v * dt + 0.5 * acc * dt * dt
        v = v + acc * dt
        if t_stance >= 0.0:
            t_stance += dt
            if t_stance >= stance_time - 1e-12:
                t_stance, leg = -1.0, 1 - leg

    foot_pos, foot_targets, com_plan = _feet_and_previews(
        t, com, stance_leg, touchdowns, stance_time, swing_height, foot_offset, plan_points)
    n = int(round(duration / dt)) + 1
    phase = (stance_leg >= 0).astype(int)
    cmd_vel = np.tile([speed, 0.0], (n_sim, 1))
    log = {
        "t": t, "com_pos": com, "com_vel": vel, "phase": phase, "stance_leg": stance_leg,
        "foot_pos": foot_pos, "f_leg": f_leg, "f_leg_des": f_leg.copy(), "f_ext": np.zeros((n_sim, 3)),
        "foot_targets": foot_targets, "joystick_pos": joystick_pos, "joystick_yaw": yaw,
        "cmd_vel": cmd_vel, "cmd_yaw_rate": np.full(n_sim, yaw_rate), "com_plan": com_plan,
        "qp_status": np.zeros(n_sim, dtype=int), "f_contact": -f_leg,
    }
    return {key: value[:n].copy() for key, value in log.items()}


def _feet_and_previews(t, com, stance_leg, touchdowns, stance_time, swing_height, foot_offset,
                       plan_points):
    n_sim = len(t)
    dt = t[1] - t[0]
    n_stance = int(round(stance_time / dt))
    foot_pos = np.zeros((n_sim, 2, 3))
    td_ticks = np.array([k for k, _, _ in touchdowns])
    # each leg: stands on its foot from TD to LO, then swings to its next TD position
    for leg in (0, 1):
        events = [(k, pos) for k, l, pos in touchdowns if l == leg]
        start = np.r_[com[0, :2] + np.array([-0.2, foot_offset if leg == 0 else -foot_offset]), 0.0]
        prev_end, prev_pos = 0, start
        for k_td, pos in events:
            span = np.arange(prev_end, k_td)
            if len(span):
                s = (span - prev_end) / max(k_td - prev_end, 1)
                foot_pos[span, leg] = prev_pos + np.outer(s, pos - prev_pos)
                foot_pos[span, leg, 2] += swing_height * np.sin(np.pi * s)
            end = min(k_td + n_stance, n_sim)
            foot_pos[k_td:end, leg] = pos
            prev_end, prev_pos = end, pos
        foot_pos[prev_end:, leg] = prev_pos

    foot_targets = np.full((n_sim, 2, 3), np.nan)
    com_plan = np.full((n_sim, plan_points, 3), np.nan)
    td_pos = np.array([pos for _, _, pos in touchdowns])
    for k in range(n_sim):
        upcoming = np.searchsorted(td_ticks, k, side="right")   # first TD strictly after k
        if upcoming + 1 < len(td_ticks):
            foot_targets[k] = td_pos[upcoming:upcoming + 2]
            end = min(td_ticks[upcoming + 1] + n_stance, n_sim - 1)   # end of the second stance
            idx = np.round(np.linspace(k, end, plan_points)).astype(int)
            com_plan[k] = com[idx]
    return foot_pos, foot_targets, com_plan
