"""Settings of the whole-body QP: the ``[wbc]`` table of a controller TOML.

All task weights act on residuals normalised by the robot's scale (forces in units of the body
weight m g, accelerations in units of g), so weights are dimensionless and comparable across
robots.  Every key is optional (its default is the field's in :class:`WbcSettings`); unknown
keys and out-of-range values raise :class:`bid_wbc.errors.ConfigError` naming ``wbc.<key>``.
The tables ``[wbc.stance]`` and ``[wbc.flight]`` override the weights of :data:`WEIGHTS` in
that phase; ``[wbc.posture]`` holds joint angles [rad] over the robot.toml's posture for this
controller (the posture task's reference and the initial pose).  Every key, with its unit,
default and meaning: docs/configuration.md.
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
    # [rad] bound of the roll and pitch of the orientation error e that angular_momentum_kp acts
    # on (None: unbounded); see multibody.MultibodyController
    angular_momentum_error_max: float | None = None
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
    compiled: bool = False  # True: the compiled whole-body tick (bid_wbc.wbc.compiled) when built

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
        if not isinstance(self.compiled, bool):
            raise ConfigError("wbc.compiled", self.compiled, "must be true or false")
        for name in ("mu", "max_leg_force", "angular_momentum_error_max"):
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
            elif name in ("strict", "compiled"):
                if not isinstance(table[name], bool):
                    raise ConfigError(f"wbc.{name}", table[name], "must be true or false",
                                      source)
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
