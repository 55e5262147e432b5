"""Parameters of the Raibert baseline (the ``[raibert]`` table of a controller file).

A Raibert controller file (``controllers/raibert.toml``) holds a ``[template]`` table with the
design values it shares with BID (mass, gravity, floor, apex height, stance time, sway offset,
swing-foot lift, first stance leg) and a ``[raibert]`` table::

    [raibert]
    leg_length = 1.0           # r0: rest length of the leg spring [m]
    leg_stiffness = 30350.0    # k: leg spring stiffness [N/m]
    placement_gain = 0.18      # k_v of the foot-placement law [s]

The ``[template]`` table of a Raibert file has no BID-only keys (``touchdown_height``,
``apex_td_min``, ``cmp_nodes``, ``gait``, ``foot_spacing``, ``replan_stance``): the leg
touches down at its rest length, so :func:`bid_wbc.config.load_controller` sets
``touchdown_height = leg_length`` (the touch-down height of a hop in place).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError
from ..tomlio import check_keys, number

RAIBERT_TEMPLATE_KEYS = frozenset({"mass", "gravity", "z_floor", "apex_height", "stance_time",
                                   "sway_offset", "swing_height", "first_stance_leg",
                                   "min_flight_time", "command_accel", "command_yaw_accel",
                                   "command_time_constant"})
"""The ``[template]`` keys a Raibert controller file may hold (the design values shared with BID;
``min_flight_time``: the sensed touch-down of a multibody robot; ``command_*``: the joystick's
command shaping, :mod:`bid_wbc.template.steering`)."""
RAIBERT_TEMPLATE_REQUIRED = ("mass", "apex_height", "stance_time", "sway_offset")


@dataclass(frozen=True)
class RaibertParams:
    """Gains of the Raibert hopping controller, SI units.

    ``leg_length`` r0 [m]: rest length of the leg spring (touch-down and lift-off length);
    ``leg_stiffness`` k [N/m]: spring stiffness of the leg in compression;
    ``placement_gain`` k_v [s]: velocity gain of the foot-placement law
    x_f = v T_s / 2 + k_v (v - v_des) (Raibert 1986).
    """

    leg_length: float = 1.0
    leg_stiffness: float = 30350.0
    placement_gain: float = 0.18
    source: str | None = None

    def __post_init__(self) -> None:
        for name, strict in (("leg_length", True), ("leg_stiffness", True),
                             ("placement_gain", False)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or not (value > 0 if strict else value >= 0):
                raise ConfigError(f"raibert.{name}", value,
                                  "must be a finite number " + ("> 0" if strict else ">= 0"),
                                  self.source)

    def check(self, mass: float, gravity: float, apex_height: float) -> None:
        """Raise a :class:`ConfigError` naming the field when the gains cannot hop: the leg
        must be shorter than the apex height (a flight phase exists) and stiff enough to hold
        the weight with less than half its length compressed (k > 2 m g / r0)."""
        src = self.source
        if not self.leg_length < apex_height:
            raise ConfigError("raibert.leg_length", self.leg_length,
                              f"must be < template.apex_height = {apex_height:g} m (the foot, "
                              "held at the rest length below the CoM, must leave the floor)", src)
        weight_stiffness = 2.0 * mass * gravity / self.leg_length
        if not self.leg_stiffness > weight_stiffness:
            raise ConfigError("raibert.leg_stiffness", self.leg_stiffness,
                              f"must be > 2 m g / leg_length = {weight_stiffness:.4g} N/m (the "
                              "leg must hold the weight with less than half its length "
                              "compressed)", src)


_KEYS = {
    "leg_length": dict(strict_min=True, minimum=0.0),
    "leg_stiffness": dict(strict_min=True, minimum=0.0),
    "placement_gain": dict(minimum=0.0),
}


def raibert_from_table(table: dict, source: str | None = None) -> RaibertParams:
    """Validate a ``[raibert]`` table (every key required, finite, in range) and build
    :class:`RaibertParams` (the checks against the template's values are
    :meth:`RaibertParams.check`)."""
    check_keys(table, set(_KEYS), "raibert", source)
    values = {key: number(table, key, "raibert", source, **bounds) for key, bounds in _KEYS.items()}
    return RaibertParams(source=source, **values)


def vertical_stance_time(mass: float, gravity: float, stiffness: float, drop_height: float) -> float:
    """Stance time [s] of a vertical spring-mass hop with a linear leg spring and no thrust.

    The CoM falls ``drop_height`` h [m] onto the spring, so it touches down at
    v_TD = sqrt(2 g h).  In stance z'' = omega^2 (r0 - z) - g with omega = sqrt(k / m): an
    oscillation of amplitude A = sqrt((g / omega^2)^2 + (v_TD / omega)^2) about the static
    compression g / omega^2, entered and left at the rest length, i.e. at the phase
    theta_0 = acos(g / (omega^2 A)) from the top of the oscillation, so
    T_s = 2 (pi - theta_0) / omega  (between half and a whole period).
    """
    omega = math.sqrt(stiffness / mass)
    static = gravity / (omega * omega)
    amplitude = math.hypot(static, math.sqrt(2.0 * gravity * drop_height) / omega)
    return 2.0 * (math.pi - math.acos(static / amplitude)) / omega


def stiffness_for_stance_time(mass: float, gravity: float, stance_time: float,
                              drop_height: float) -> float:
    """The stiffness k [N/m] whose vertical hop (:func:`vertical_stance_time`) lasts
    ``stance_time`` [s] (bisection; the stance time falls monotonically with k)."""
    low, high = 1e-3 * mass, 1e9 * mass
    for _ in range(200):
        mid = math.sqrt(low * high)
        if vertical_stance_time(mass, gravity, mid, drop_height) > stance_time:
            low = mid
        else:
            high = mid
    return math.sqrt(low * high)
