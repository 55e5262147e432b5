"""A reference implementation of the paper's point-mass BID running loop, for the benchmarks.

    python benchmarks/reference_point_mass.py [TICKS]     # ticks/s of the reference loop

Written for the benchmarks, independently of the ``bid_wbc`` package (it imports nothing of
it, and no numpy): plain Python floats and lists, the paper's equations taken literally, one
function per step of its computation flow (Fig. 5), no caching and no algebraic shortcuts.
``benchmarks/references.py`` times it beside the package's point-mass loop in the same process
and run (``bid-wbc bench``: ``pm_loop_over_reference``), and ``tests/test_bench.py`` checks that
it runs the point mass like the package does (apex heights), not how fast.

The loop, 1 kHz (the paper, Sec. III and IV):

* flight: the CoM is ballistic (3)-(4); every tick the touch-down is predicted from the measured
  state (5)-(7) and both upcoming stances are replanned from it (Sec. III-F): the vertical
  quartic (8)-(17) (pseudo-inverse (10), null-space vector (11), closed-form root (17)), the
  flight after it, the horizontal quintics (18)-(20) towards the joystick's touch-down target
  (Sec. III-G) with the force focusing (21)-(27) by the paper's three-sample trick on ``n``
  evenly spread evaluation times (the midpoints of n equal parts of [0, T_s]: the CMP (21) is
  0/0 at the stance ends); the leg force is zero;
* touch-down when the CoM is below z_TD = z_floor + Delta z_TD (7) and descending (Sec. III-A):
  the stance is planned once from the measured state, its foot lands on the stance's mean CMP
  (Sec. III-E), and it runs as feed-forward in t_s (28) (the mean of the planned force over
  each tick, so that the 1 ms hold does not cost apex height), projected on the leg (29);
  the two stances after it are previewed each tick (both foot targets known at all times);
* take-off after T_s; the massless swing foot follows a quintic spline to its target;
* the plant: a point mass under the leg force, an external push and gravity, the force held
  over the tick and the motion integrated exactly.
"""
from __future__ import annotations

import math
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: the paper's design parameters (Sec. IV; controllers/paper.toml has the same)
PAPER = {
    "mass": 50.0,              # m [kg]
    "gravity": 9.81,           # g [m/s^2]
    "z_floor": 0.0,            # [m]
    "apex_height": 1.1,        # Delta z_apex,des [m]
    "touchdown_height": 1.0,   # Delta z_TD,des [m]
    "stance_time": 0.15,       # T_s [s]
    "sway_offset": 0.06,       # Delta x_com,TD [m]
    "apex_td_min": 0.05,       # Delta_apex,TD,min [m]
    "nodes": 16,               # n evaluation times of the focusing cost (n >= 10, Sec. III-D)
    "swing_height": 0.15,      # swing-foot lift [m]
    "dt": 0.001,               # control period [s]
}
LEFT, RIGHT = 0, 1


# ------------------------------------------------------------------ small linear algebra
def solve(a: list[list[float]], b: list[float]) -> list[float]:
    """x with a x = b (Gaussian elimination with partial pivoting; a is square)."""
    n = len(b)
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(m[r][col]))
        m[col], m[pivot] = m[pivot], m[col]
        for r in range(col + 1, n):
            factor = m[r][col] / m[col][col]
            for c in range(col, n + 1):
                m[r][c] -= factor * m[col][c]
    x = [0.0] * n
    for r in range(n - 1, -1, -1):
        x[r] = (m[r][n] - sum(m[r][c] * x[c] for c in range(r + 1, n))) / m[r][r]
    return x


def pinv_solution(bmat: list[list[float]], b: list[float]) -> list[float]:
    """p_0 = B^T (B B^T)^-1 b (10): the least-norm solution of B p = b (B has full row rank)."""
    rows, cols = len(bmat), len(bmat[0])
    gram = [[sum(bmat[i][k] * bmat[j][k] for k in range(cols)) for j in range(rows)]
            for i in range(rows)]
    y = solve(gram, b)
    return [sum(bmat[i][k] * y[i] for i in range(rows)) for k in range(cols)]


def null_vector(bmat: list[list[float]]) -> list[float]:
    """r = [-B_square^-1 b_final; 1] (11): B r = 0, b_final the last column of B."""
    square = [row[:-1] for row in bmat]
    last = [row[-1] for row in bmat]
    return [-x for x in solve(square, last)] + [1.0]


def dot(a: list[float], b: list[float]) -> float:
    return sum(x * y for x, y in zip(a, b))


# ------------------------------------------------------------------ time rows (2)
def pos_row(t: float, n: int = 6) -> list[float]:
    """t_sigma^T(t) = [1, t, t^2, ...] (n entries)."""
    row = [1.0]
    for _ in range(n - 1):
        row.append(row[-1] * t)
    return row


def vel_row(t: float, n: int = 6) -> list[float]:
    """t_sigma_dot^T(t) = [0, 1, 2 t, 3 t^2, ...]."""
    powers = pos_row(t, n)
    return [0.0] + [i * powers[i - 1] for i in range(1, n)]


def acc_row(t: float, n: int = 6) -> list[float]:
    """t_sigma_ddot^T(t) = [0, 0, 2, 6 t, 12 t^2, ...]."""
    powers = pos_row(t, n)
    return [0.0, 0.0] + [i * (i - 1) * powers[i - 2] for i in range(2, n)]


# ------------------------------------------------------------------ flight (3)-(7)
def touchdown_dz(z: float, zdot: float, p: dict) -> float:
    """Delta z_TD (7): at least Delta_apex,TD,min below this flight's apex."""
    g = p["gravity"]
    return min(p["touchdown_height"], z - p["z_floor"] + zdot * zdot / (2.0 * g)
               - p["apex_td_min"])


def time_to_touchdown(z: float, zdot: float, z_td: float, g: float) -> float:
    """Delta t_TD (6) with Delta t_apex = zdot / g (5)."""
    t_apex = zdot / g
    return t_apex + math.sqrt(max(t_apex * t_apex + 2.0 / g * (z - z_td), 0.0))


def ballistic(pos: list[float], vel: list[float], t: float, g: float):
    """CoM position and velocity after t seconds of flight (3), (4)."""
    return ([pos[0] + vel[0] * t, pos[1] + vel[1] * t, pos[2] + vel[2] * t - 0.5 * g * t * t],
            [vel[0], vel[1], vel[2] - g * t])


# ------------------------------------------------------------------ steering (Sec. III-G)
class Joystick:
    """Heading-frame velocity and yaw rate integrated to a sway-free nominal path."""

    def __init__(self, x: float, y: float):
        self.x, self.y, self.yaw = x, y, 0.0
        self.vx = self.vy = self.yaw_rate = 0.0

    def displacement(self, horizon: float) -> tuple[float, float]:
        """World displacement along the arc of constant commands over ``horizon`` [s]."""
        w, yaw = self.yaw_rate, self.yaw
        if abs(w * horizon) < 1e-9:
            c, s = math.cos(yaw), math.sin(yaw)
            return horizon * (c * self.vx - s * self.vy), horizon * (s * self.vx + c * self.vy)
        int_cos = (math.sin(yaw + w * horizon) - math.sin(yaw)) / w
        int_sin = (math.cos(yaw) - math.cos(yaw + w * horizon)) / w
        return (int_cos * self.vx - int_sin * self.vy, int_sin * self.vx + int_cos * self.vy)

    def integrate(self, dt: float) -> None:
        dx, dy = self.displacement(dt)
        self.x += dx
        self.y += dy
        self.yaw += self.yaw_rate * dt

    def target(self, horizon: float, leg: int, sway: float) -> list[float]:
        """Desired CoM position at a touch-down of ``leg`` ``horizon`` seconds ahead: the
        extrapolated nominal path, offset towards the leg's side (left +) by ``sway``."""
        dx, dy = self.displacement(horizon)
        yaw = self.yaw + self.yaw_rate * horizon
        side = sway if leg == LEFT else -sway
        return [self.x + dx - math.sin(yaw) * side, self.y + dy + math.cos(yaw) * side]


# ------------------------------------------------------------------ one stance (8)-(27)
def plan_vertical(z_td: float, zdot_td: float, p: dict) -> list[float]:
    """p_z (9) of the quartic z(t_s): the four linear BCs (8) and the apex height (15)-(17)."""
    g, T = p["gravity"], p["stance_time"]
    bz = [pos_row(0.0, 5), vel_row(0.0, 5), acc_row(0.0, 5), acc_row(T, 5)]   # (8)
    p0 = pinv_solution(bz, [z_td, zdot_td, -g, -g])                            # (10)
    r = null_vector(bz)                                                         # (11)
    z_apex = p["z_floor"] + p["apex_height"]                                    # (15)
    radicand = g * (g * T * T - 4.0 * zdot_td * T + 8.0 * (z_apex - z_td))
    if not radicand > (g * T) ** 2:
        raise ValueError(f"apex {z_apex} m unreachable from z = {z_td}, zdot = {zdot_td}")
    p_tilde = (2.0 * zdot_td - g * T - math.sqrt(radicand)) / (4.0 * T**3)     # (17)
    return [a + b * p_tilde for a, b in zip(p0, r)] + [0.0]                     # (9), p5 = 0


def evaluation_times(p_z: list[float], p: dict) -> list[tuple]:
    """The n evaluation times of the focusing (Sec. III-D), the midpoints of n equal parts of
    [0, T_s] (the CMP (21) is 0/0 at the stance ends): per time the rows t_chi^T, t_chi_ddot^T
    and the vertical plan's z - z_floor and f_leg,z / m = zddot + g there."""
    n, T, g = p["nodes"], p["stance_time"], p["gravity"]
    nodes = []
    for k in range(n):
        t = (k + 0.5) * T / n
        rp, ra = pos_row(t), acc_row(t)
        nodes.append((rp, ra, dot(rp, p_z) - p["z_floor"], dot(ra, p_z) + g))
    return nodes


def cmp_points(p_chi: list[float], nodes: list[tuple]) -> list[float]:
    """chi_int(t_s) (21) at the evaluation times: the leg force's ground intersection point,
    chi - f_leg,chi / f_leg,z (z - z_floor)."""
    return [dot(rp, p_chi) - dot(ra, p_chi) / fz * height for rp, ra, height, fz in nodes]


def mean_square_deviation(points: list[float]) -> float:
    """chi_int,ms (22)-(25) as sums over the evaluation times."""
    mean = sum(points) / len(points)
    return sum((x - mean) ** 2 for x in points) / len(points)


def plan_stance(leg: int, t_start: float, pos: list[float], vel: list[float],
                joystick: Joystick, t_now: float, p: dict) -> dict:
    """The stance of ``leg`` from the touch-down state (pos, vel) at absolute time t_start."""
    g, T = p["gravity"], p["stance_time"]
    p_z = plan_vertical(pos[2], vel[2], p)
    z_to, zdot_to = dot(pos_row(T), p_z), dot(vel_row(T), p_z)                # (12), (13)
    dz_td = touchdown_dz(z_to, zdot_to, p)
    t_f = time_to_touchdown(z_to, zdot_to, p["z_floor"] + dz_td, g)           # T_f (5), (6)
    target = joystick.target(t_start + T + t_f - t_now, 1 - leg, p["sway_offset"])
    b_chi = [pos_row(0.0), vel_row(0.0), acc_row(0.0), acc_row(T),
             [a + t_f * b for a, b in zip(pos_row(T), vel_row(T))]]            # (19)
    r = null_vector(b_chi)                                                     # (11)
    nodes = evaluation_times(p_z, p)
    coeffs, foot = [], []
    for axis in (0, 1):
        p0 = pinv_solution(b_chi, [pos[axis], vel[axis], 0.0, 0.0, target[axis]])   # (10)
        eps = [mean_square_deviation(cmp_points([a + s * b for a, b in zip(p0, r)], nodes))
               for s in (-1.0, 0.0, 1.0)]                                      # (26)
        p_star = (eps[0] - eps[2]) / (2.0 * (eps[0] + eps[2] - 2.0 * eps[1]))  # (27)
        p_chi = [a + p_star * b for a, b in zip(p0, r)]                        # (20)
        coeffs.append(p_chi)
        points = cmp_points(p_chi, nodes)
        foot.append(sum(points) / len(points))                                 # (22)
    coeffs.append(p_z)
    return {"leg": leg, "t_start": t_start, "coeffs": coeffs, "foot": foot,
            "takeoff_pos": [dot(pos_row(T), c) for c in coeffs],
            "takeoff_vel": [dot(vel_row(T), c) for c in coeffs], "flight_time": t_f}


def plan_after(stance: dict, joystick: Joystick, t_now: float, p: dict) -> dict:
    """The stance after ``stance``'s flight (the two-step preview, Fig. 4)."""
    pos, vel = ballistic(stance["takeoff_pos"], stance["takeoff_vel"], stance["flight_time"],
                         p["gravity"])
    t_td = stance["t_start"] + p["stance_time"] + stance["flight_time"]
    return plan_stance(1 - stance["leg"], t_td, pos, vel, joystick, t_now, p)


def swing_position(lift: list[float], target: list[float], t_lift: float, t_land: float,
                   t: float, height: float) -> list[float]:
    """The swing foot on a quintic blend from its lift-off point, lifted by ``height``."""
    s = 1.0 if t_land <= t_lift else min(max((t - t_lift) / (t_land - t_lift), 0.0), 1.0)
    blend = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
    return [lift[0] + (target[0] - lift[0]) * blend, lift[1] + (target[1] - lift[1]) * blend,
            lift[2] + (target[2] - lift[2]) * blend + 16.0 * height * s * s * (1.0 - s) ** 2]


# ------------------------------------------------------------------ scenario
def load_scenario(path: str | Path = ROOT / "examples" / "scenarios" / "default.toml") -> dict:
    """Duration [s], joystick keyframes [t, vx, vy, yaw rate] (linear or step) and pushes
    ([fx, fy, fz] N, start s, end s) of a scenario file (the package's format, read here with
    tomllib)."""
    with open(path, "rb") as handle:
        table = tomllib.load(handle)
    joystick = table.get("joystick", {})
    return {"duration": float(table.get("duration", 12.0)), "dt": float(table.get("dt", 0.001)),
            "keyframes": [list(map(float, row)) for row in joystick.get("keyframes", [[0.0] * 4])],
            "interpolation": joystick.get("interpolation", "linear"),
            "pushes": [(list(map(float, push["force"])), float(push["start"]),
                        float(push["end"])) for push in table.get("push", [])]}


def joystick_at(scenario: dict, t: float) -> list[float]:
    """(vx, vy, yaw rate) of the keyframes at time t."""
    frames = scenario["keyframes"]
    i = 0
    while i + 1 < len(frames) and frames[i + 1][0] <= t:
        i += 1
    if t < frames[0][0] or i + 1 >= len(frames) or scenario["interpolation"] == "step":
        return frames[i][1:]
    a, b = frames[i], frames[i + 1]
    w = (t - a[0]) / (b[0] - a[0])
    return [a[j] + w * (b[j] - a[j]) for j in (1, 2, 3)]


def push_at(scenario: dict, t: float, dt: float) -> list[float]:
    """Mean external force over the tick [t, t + dt]."""
    total = [0.0, 0.0, 0.0]
    for force, start, end in scenario["pushes"]:
        overlap = min(end, t + dt) - max(start, t)
        if overlap > 0.0:
            for j in range(3):
                total[j] += force[j] * min(overlap, dt) / dt
    return total


# ------------------------------------------------------------------ the loop
def run(ticks: int | None = None, scenario: dict | None = None, params: dict | None = None,
        record: bool = False) -> dict:
    """Run the closed loop for ``ticks`` control ticks (default: the scenario's duration).

    Returns ``ticks``, ``stances``, ``apexes`` (the apex height z + zdot^2 / (2 g) [m] at the
    start of each flight after a stance, exact for the ballistic flight), ``touchdowns``
    (the stance feet [m]) and ``com_pos`` (the final CoM position [m]); with ``record`` also
    ``trace``: one (t, x, y, z) per tick."""
    p = dict(PAPER, **(params or {}))
    scenario = scenario or load_scenario()
    dt, g, m, T = p["dt"], p["gravity"], p["mass"], p["stance_time"]
    n_ticks = ticks if ticks is not None else round(scenario["duration"] / dt)
    stance_ticks = math.ceil(T / dt - 1e-9)
    pos, vel = [0.0, 0.0, p["z_floor"] + p["apex_height"]], [0.0, 0.0, 0.0]  # at rest, apex
    joystick = Joystick(pos[0], pos[1])
    feet = [joystick.target(0.0, leg, p["sway_offset"]) + [p["z_floor"]] for leg in (0, 1)]
    lift = [f[:] for f in feet]
    lift_time = [0.0, 0.0]
    next_leg, stance, k_stance = LEFT, None, 0
    out = {"ticks": n_ticks, "stances": 0, "apexes": [], "touchdowns": [], "trace": []}
    for k in range(n_ticks):
        t = k * dt
        joystick.vx, joystick.vy, joystick.yaw_rate = joystick_at(scenario, t)
        if stance is not None and k_stance >= stance_ticks:          # take-off
            lift[stance["leg"]] = feet[stance["leg"]][:]
            lift_time[stance["leg"]] = t
            next_leg, stance = 1 - stance["leg"], None
            out["apexes"].append(pos[2] + vel[2] ** 2 / (2.0 * g))
        if stance is None:
            dz_td = touchdown_dz(pos[2], vel[2], p)
            if pos[2] < p["z_floor"] + dz_td and vel[2] < 0.0:      # touch-down
                stance, k_stance = plan_stance(next_leg, t, pos, vel, joystick, t, p), 0
                feet[next_leg] = stance["foot"] + [p["z_floor"]]
                out["stances"] += 1
                out["touchdowns"].append(feet[next_leg][:])
        if stance is not None:
            t_s = k_stance * dt
            t_end = min(t_s + dt, T)
            rows = [a - b for a, b in zip(vel_row(t_end), vel_row(t_s))]
            acc = [dot(rows, c) / dt for c in stance["coeffs"]]    # (28), the tick's mean
            f_des = [m * acc[0], m * acc[1], m * (acc[2] + g)]        # F_leg,des (1)
            u = [f - c for f, c in zip(feet[stance["leg"]], pos)]
            scale = dot(u, f_des) / dot(u, u)
            f_leg = [scale * x for x in u]                            # (29)
            first = plan_after(stance, joystick, t, p)
            second = plan_after(first, joystick, t, p)
            k_stance += 1
        else:
            dt_td = time_to_touchdown(pos[2], vel[2], p["z_floor"] + dz_td, g)
            td_pos, td_vel = ballistic(pos, vel, dt_td, g)
            first = plan_stance(next_leg, t + dt_td, td_pos, td_vel, joystick, t, p)
            second = plan_after(first, joystick, t, p)
            f_leg = [0.0, 0.0, 0.0]
        for plan in (first, second):                                  # the swing feet
            leg = plan["leg"]
            if stance is None or leg != stance["leg"]:
                feet[leg] = swing_position(lift[leg], plan["foot"] + [p["z_floor"]],
                                           lift_time[leg], plan["t_start"], t,
                                           p["swing_height"])
        f_ext = push_at(scenario, t, dt)
        acc = [(f_leg[j] + f_ext[j]) / m for j in range(3)]
        acc[2] -= g
        for j in range(3):                                            # exact for the hold
            pos[j] += vel[j] * dt + 0.5 * dt * dt * acc[j]
            vel[j] += acc[j] * dt
        joystick.integrate(dt)
        if record:
            out["trace"].append((t + dt, pos[0], pos[1], pos[2]))
        if not pos[2] > p["z_floor"]:
            raise RuntimeError(f"t = {t + dt:.3f} s: the CoM reached the floor")
    out["com_pos"] = pos
    return out


def ticks_per_second(ticks: int = 2000, scenario: dict | None = None) -> float:
    """Speed of the reference loop [ticks/s] over ``ticks`` ticks of ``scenario`` (default:
    examples/scenarios/default.toml)."""
    scenario = scenario or load_scenario()
    start = time.perf_counter()
    run(ticks, scenario)
    return ticks / (time.perf_counter() - start)


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    print(f"reference point-mass loop: {ticks_per_second(n):,.0f} ticks/s over {n} ticks")
