"""Settings of the whole-body QP: the ``[wbc]`` table of a controller TOML.

All task weights act on residuals normalised by the robot's scale (forces in units of the body
weight m g, accelerations in units of g), so weights are dimensionless and comparable across
robots.  Every key is optional; unknown keys and out-of-range values raise
:class:`bid_wbc.errors.ConfigError` naming ``wbc.<key>``::

    [wbc]
    w_momentum = 1.0             # linear momentum rate -> F_com,des (the main task)
    w_angular_momentum = 1e-2    # angular momentum rate -> 0 (free-flyer robots only)
    w_swing_foot = 1e-1          # swing-foot frame acceleration (PD on position, multibody only)
    w_posture = 1e-3             # joint acceleration (PD towards the neutral posture)
    reg_acceleration = 1e-9      # regularisation of v_dot
    reg_force = 1e-9             # regularisation of the contact forces
    reg_torque = 1e-9            # regularisation of the joint torques
    swing_kp = 400.0             # [1/s^2]
    swing_kd = 40.0              # [1/s]
    posture_kp = 100.0           # [1/s^2]
    posture_kd = 20.0            # [1/s]
    eps_abs = 1e-9               # ProxQP tolerance on the normalised problem (~5e-7 N for 50 kg)
    max_iter = 200               # ProxQP iterations per tick, warm solve + cold retry (typical: 2-10)
    # time_limit = 0.002         # wall-clock limit per tick [s] for a real robot's loop: no cold
    #                            # retry once exceeded (default: none; a simulated run then
    #                            # depends on the machine's speed)
    strict = false               # true: raise NoSolutionFound instead of the fallback
    # mu = 1.0                   # override robot.toml [contact] mu [-]
    # max_leg_force = 10000.0    # override robot.toml [contact] max_leg_force [N]
    # --- multibody robots with feet (contact model "rigid_foot")
    w_torso = 0.0                # torso orientation: angular acceleration PD to the heading
    torso_kp = 200.0             # [1/s^2]
    torso_kd = 30.0              # [1/s]
    angular_momentum_kp = 0.0    # stance: angular momentum rate = I_G (kp e - kd w_err) [1/s^2]
    angular_momentum_kd = 0.0    # [1/s]   (e: torso orientation error; 0, 0: rate -> 0)
    contact_damping = 20.0       # stance foot acceleration = -damping * its velocity [1/s]
    contact_ramp_time = 0.01     # a new contact's force limit ramps from 0 over this [s]
    torso_yaw_weight = 1.0       # relative weight of the torso task's yaw row
    torso_yaw_kp = 200.0         # the torso task's gains about the vertical [1/s^2]
    torso_yaw_kd = 30.0          # [1/s]
    angular_momentum_yaw_weight = 1.0  # ... of the angular-momentum task's yaw row
    swing_yaw_weight = 1.0       # ... of the swing foot orientation's yaw row
    posture_leg_weight = 1.0     # ... of the posture rows of the leg joints (root to a foot)
    # Per-phase weights: tables [wbc.stance] and [wbc.flight] override any weight (w_*, *_yaw_weight)
    # in that phase, e.g.  [wbc.flight]  w_torso = 0.01
    # The posture: a table [wbc.posture] of joint angles [rad] overrides the robot.toml's
    # [posture.joints] for this controller (the posture task's reference and the initial pose),
    # e.g.  [wbc.posture]  left_knee_joint = 0.3
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

from ..errors import ConfigError
from ..tomlio import check_keys, finite_float, number
MAX_ITER_LIMIT = 100_000
"""Largest ``max_iter`` accepted (a tick of the point mass then takes at most ~0.1 s)."""

WEIGHTS = ("w_momentum", "w_angular_momentum", "w_swing_foot", "w_posture", "w_torso",
           "torso_yaw_weight", "angular_momentum_yaw_weight", "swing_yaw_weight",
           "posture_leg_weight")
"""Task weights (and the yaw rows' relative weights) that ``[wbc.stance]`` / ``[wbc.flight]``
may override."""
_NON_NEGATIVE = ("w_angular_momentum", "w_swing_foot", "w_posture", "reg_acceleration",
                 "reg_force", "reg_torque", "swing_kp", "swing_kd", "posture_kp", "posture_kd",
                 "w_torso", "torso_kp", "torso_kd", "angular_momentum_kp",
                 "angular_momentum_kd", "contact_damping", "contact_ramp_time",
                 "torso_yaw_weight", "angular_momentum_yaw_weight", "swing_yaw_weight",
                 "torso_yaw_kp", "torso_yaw_kd", "posture_leg_weight")


@dataclass(frozen=True)
class WbcSettings:
    """Weights, gains and solver settings of :class:`bid_wbc.wbc.WholeBodyController`.

    Weights and regularisations are dimensionless (normalised residuals, see the module doc).
    With the regularisations <= 1e-8 and all inequalities inactive, the point-mass leg force
    equals the projection (29) to about ``reg / w_momentum`` relative.
    """

    w_momentum: float = 1.0
    w_angular_momentum: float = 1e-2
    w_swing_foot: float = 1e-1
    w_posture: float = 1e-3
    reg_acceleration: float = 1e-9
    reg_force: float = 1e-9
    reg_torque: float = 1e-9
    swing_kp: float = 400.0   # [1/s^2]
    swing_kd: float = 40.0    # [1/s]
    posture_kp: float = 100.0  # [1/s^2]
    posture_kd: float = 20.0  # [1/s]
    eps_abs: float = 1e-9
    max_iter: int = 200
    time_limit: float | None = None  # [s] wall-clock limit per tick; None: none (max_iter bounds)
    strict: bool = False
    mu: float | None = None            # [-] overrides the robot's mu when set
    max_leg_force: float | None = None  # [N] overrides the robot's max_leg_force when set
    w_torso: float = 0.0
    torso_kp: float = 200.0   # [1/s^2]
    torso_kd: float = 30.0    # [1/s]
    angular_momentum_kp: float = 0.0  # [1/s^2]
    angular_momentum_kd: float = 0.0  # [1/s]
    contact_damping: float = 20.0     # [1/s]
    contact_ramp_time: float = 0.01   # [s]
    torso_yaw_weight: float = 1.0
    torso_yaw_kp: float = 200.0  # [1/s^2]
    torso_yaw_kd: float = 30.0   # [1/s]
    angular_momentum_yaw_weight: float = 1.0
    swing_yaw_weight: float = 1.0
    posture_leg_weight: float = 1.0  # relative weight of the leg joints' posture rows
    stance: tuple[tuple[str, float], ...] = ()  # per-phase weight overrides ((name, value), ...)
    flight: tuple[tuple[str, float], ...] = ()
    posture: tuple[tuple[str, float], ...] = ()  # joint angles over robot.toml's [rad]

    def __post_init__(self) -> None:
        for name in _NON_NEGATIVE:
            finite_float(getattr(self, name), f"wbc.{name}", minimum=0.0)
        for phase in ("stance", "flight"):
            for name, value in getattr(self, phase):
                if name not in WEIGHTS:
                    raise ConfigError(f"wbc.{phase}.{name}", value,
                                      f"unknown weight; weights: {', '.join(WEIGHTS)}")
                finite_float(value, f"wbc.{phase}.{name}", minimum=0.0,
                             strict_min=name == "w_momentum")
        for joint, value in self.posture:
            if not isinstance(joint, str):
                raise ConfigError("wbc.posture", joint, "joint names must be strings")
            finite_float(value, f"wbc.posture.{joint}")
        finite_float(self.w_momentum, "wbc.w_momentum", minimum=0.0, strict_min=True)
        finite_float(self.eps_abs, "wbc.eps_abs", minimum=0.0, maximum=1e-2, strict_min=True)
        _check_max_iter(self.max_iter)
        if self.time_limit is not None:
            finite_float(self.time_limit, "wbc.time_limit", minimum=0.0, maximum=10.0,
                         strict_min=True)
        if not isinstance(self.strict, bool):
            raise ConfigError("wbc.strict", self.strict, "must be true or false")
        for name in ("mu", "max_leg_force"):
            value = getattr(self, name)
            if value is not None:
                finite_float(value, f"wbc.{name}", minimum=0.0, strict_min=True)

    def weight(self, name: str, phase: str) -> float:
        """Weight ``name`` (one of :data:`WEIGHTS`) in ``phase`` ("stance" or "flight")."""
        for key, value in getattr(self, phase):
            if key == name:
                return value
        return getattr(self, name)

    def with_strict(self, strict: bool = True) -> "WbcSettings":
        """A copy with ``strict`` set (raise :class:`NoSolutionFound` instead of the fallback)."""
        return replace(self, strict=strict)

    @classmethod
    def from_table(cls, table: dict | None, source: str | None = None) -> "WbcSettings":
        """Validate the ``[wbc]`` table of a controller TOML (``{}`` or None -> defaults)."""
        table = dict(table or {})
        names = {f.name for f in fields(cls)}
        check_keys(table, names, "wbc", source or "")
        subtables = {}  # [wbc.stance], [wbc.flight] weights; [wbc.posture] joint angles
        for phase in ("stance", "flight"):
            sub = table.pop(phase, {})
            if not isinstance(sub, dict):
                raise ConfigError(f"wbc.{phase}", sub, "must be a table of weights", source)
            check_keys(sub, set(WEIGHTS), f"wbc.{phase}", source or "")
            subtables[phase] = tuple((name, number(sub, name, f"wbc.{phase}", source,
                                                   minimum=0.0, strict_min=name == "w_momentum"))
                                     for name in sorted(sub))
        posture = table.pop("posture", {})
        if not isinstance(posture, dict):
            raise ConfigError("wbc.posture", posture, "must be a table of joint angles [rad]",
                              source)
        subtables["posture"] = tuple((joint, number(posture, joint, "wbc.posture", source))
                                     for joint in sorted(posture))
        names -= {"stance", "flight", "posture"}
        values: dict = {}
        defaults = cls()
        for name in names:
            if name not in table:
                continue
            default = getattr(defaults, name)
            if name == "max_iter":
                values[name] = _check_max_iter(table[name], source)
            elif name == "time_limit":
                values[name] = number(table, name, "wbc", source, minimum=0.0, maximum=10.0,
                                      strict_min=True)
            elif name == "strict":
                if not isinstance(table[name], bool):
                    raise ConfigError("wbc.strict", table[name], "must be true or false", source)
                values[name] = table[name]
            elif name in ("mu", "max_leg_force"):
                values[name] = number(table, name, "wbc", source, minimum=0.0, strict_min=True)
            elif name in ("w_momentum", "eps_abs"):
                values[name] = number(table, name, "wbc", source, minimum=0.0, strict_min=True,
                                      maximum=1e-2 if name == "eps_abs" else None)
            else:
                values[name] = number(table, name, "wbc", source, default=default, minimum=0.0)
        return cls(**values, **subtables)


def _check_max_iter(value, source: str | None = None) -> int:
    """``wbc.max_iter``: an integer from 1 to :data:`MAX_ITER_LIMIT`."""
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_ITER_LIMIT:
        raise ConfigError("wbc.max_iter", value,
                          f"must be an integer from 1 to {MAX_ITER_LIMIT:,}", source)
    return value
