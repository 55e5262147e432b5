"""Controller configuration: the template's design parameters (and the raw ``[wbc]`` table).

A controller file ``controllers/<name>.toml`` holds ``description``, a ``[template]`` table
(:class:`TemplateParams`, checked by :func:`template_from_table`: ranges in :data:`_FLOAT_KEYS`
and ``TemplateParams.__post_init__``), an optional ``[wbc]`` table (kept raw here, read by
:mod:`bid_wbc.wbc.settings`) and, for the Raibert baseline, a ``[raibert]`` table.  Every key,
with its unit, default and meaning: docs/configuration.md.

A file with a ``[raibert]`` table is a controller of the Raibert baseline
(:mod:`bid_wbc.baseline`): its ``[template]`` holds only the values shared with BID, see
:mod:`bid_wbc.baseline.params`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import ConfigError
from .resources import resolve
from .tomlio import check_keys, number, read_toml, take_table

if TYPE_CHECKING:
    from .baseline.params import RaibertParams

LEGS = ("left", "right")
GAITS = ("alternating", "two_feet")


@dataclass(frozen=True)
class TemplateParams:
    """Design parameters of the BID template (paper Sec. III-IV), SI units."""

    mass: float = 50.0
    gravity: float = 9.81
    z_floor: float = 0.0
    apex_height: float = 1.1
    touchdown_height: float = 1.0
    stance_time: float = 0.15
    sway_offset: float = 0.06
    apex_td_min: float = 0.05
    cmp_nodes: int = 16
    swing_height: float = 0.15
    first_stance_leg: str = "left"
    gait: str = "alternating"
    foot_spacing: float = 0.2
    min_flight_time: float = 0.05
    replan_stance: bool = False
    command_accel: float | None = None      # [m/s^2], bid_wbc.template.steering
    command_yaw_accel: float | None = None  # [rad/s^2]
    command_time_constant: float | None = None  # [s]
    reach_forward: float | None = None   # [m], bid_wbc.template.reach (None: no limit, the paper)
    reach_inward: float | None = None    # [m]
    reach_outward: float | None = None   # [m]
    path_error_max: float | None = None  # [m], Joystick.follow (None: the paper)
    velocity_error_max: float | None = None  # [m/s], Joystick.absorb (None: the paper)
    sensed_foot_tolerance: float | None = None  # [m], BidPlanner._foothold (None: the paper)
    swing_landing_speed: float = 0.0  # [m/s] on terrain, bid_wbc.template.swing (0: the paper)
    flat_landing_speed: float = 0.0  # [m/s] the same on the flat floor (0: the paper)
    # ((speed [m/s], landing speed [m/s]), ...) on the flat floor (None: flat_landing_speed)
    flat_landing_speed_schedule: tuple[tuple[float, float], ...] | None = None
    landing_leg_margin: float | None = None  # [m] on terrain, BidPlanner.step (None: no bound)
    # [m] the apex of a flight over an obstacle above its top (None: apex_height), template.ground
    obstacle_apex_height: float | None = None
    obstacle_foothold_margin: float = 0.0  # [m] a sole's footholds further from obstacles, .sole
    # ((speed [m/s], T_s [s]), ...), bid_wbc.template.timing (None: stance_time, the paper)
    stance_time_schedule: tuple[tuple[float, float], ...] | None = None
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        src = self.source
        for name in ("mass", "gravity", "stance_time"):
            value = getattr(self, name)
            if not value > 0:
                raise ConfigError(f"template.{name}", value, "must be > 0", src)
        if not self.touchdown_height > 0:
            raise ConfigError("template.touchdown_height", self.touchdown_height, "must be > 0", src)
        if not self.apex_td_min > 0:
            raise ConfigError("template.apex_td_min", self.apex_td_min, "must be > 0", src)
        if self.touchdown_height >= self.apex_height:
            raise ConfigError("template.touchdown_height", self.touchdown_height,
                              f"must be < template.apex_height = {self.apex_height:g}", src)
        if self.apex_height - self.touchdown_height < self.apex_td_min:
            raise ConfigError("template.apex_td_min", self.apex_td_min,
                              "must be <= apex_height - touchdown_height "
                              f"= {self.apex_height - self.touchdown_height:g}", src)
        if self.sway_offset < 0:
            raise ConfigError("template.sway_offset", self.sway_offset, "must be >= 0", src)
        if self.sway_offset > self.touchdown_height / 4:
            raise ConfigError("template.sway_offset", self.sway_offset,
                              f"must be <= touchdown_height / 4 = {self.touchdown_height / 4:g} m "
                              "(the leg leans at most about 14 degrees sideways at touch-down)",
                              src)
        if self.swing_height < 0:
            raise ConfigError("template.swing_height", self.swing_height, "must be >= 0", src)
        for name in ("swing_landing_speed", "flat_landing_speed"):
            if not 0 <= getattr(self, name) <= 10:
                raise ConfigError(f"template.{name}", getattr(self, name),
                                  "must be >= 0 and <= 10 [m/s]", src)
        if self.landing_leg_margin is not None and not 0 <= self.landing_leg_margin <= 10:
            raise ConfigError("template.landing_leg_margin", self.landing_leg_margin,
                              "must be >= 0 and <= 10 [m]", src)
        if self.obstacle_apex_height is not None and not 0 < self.obstacle_apex_height <= 10:
            raise ConfigError("template.obstacle_apex_height", self.obstacle_apex_height,
                              "must be > 0 and <= 10 [m]", src)
        if not 0 <= self.obstacle_foothold_margin <= 1:
            raise ConfigError("template.obstacle_foothold_margin", self.obstacle_foothold_margin,
                              "must be >= 0 and <= 1 [m]", src)
        if not isinstance(self.cmp_nodes, int) or isinstance(self.cmp_nodes, bool) \
                or not 6 <= self.cmp_nodes <= 200:
            raise ConfigError("template.cmp_nodes", self.cmp_nodes,
                              "must be an integer from 6 to 200 (6 Gauss nodes integrate (25) exactly)",
                              src)
        if self.gait not in GAITS:
            raise ConfigError("template.gait", self.gait, f"one of {', '.join(GAITS)}", src)
        for name in ("foot_spacing", "min_flight_time"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"template.{name}", getattr(self, name), "must be >= 0", src)
        for name in ("command_accel", "command_yaw_accel", "command_time_constant"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float))
                                          and not isinstance(value, bool)
                                          and 0 < value <= 1000):
                raise ConfigError(f"template.{name}", value, "must be > 0 and <= 1000", src)
        reach = (self.reach_forward, self.reach_inward, self.reach_outward)
        if any(v is not None for v in reach):
            for name, value in zip(("reach_forward", "reach_inward", "reach_outward"), reach):
                if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                        and 0 <= value <= 10):
                    raise ConfigError(f"template.{name}", value, "must be >= 0 and <= 10 [m] "
                                      "(give reach_forward, reach_inward and reach_outward "
                                      "together, or none)", src)
        if self.stance_time_schedule is not None:  # checked, kept as pairs of floats
            object.__setattr__(self, "stance_time_schedule", _schedule_pairs(
                self.stance_time_schedule, "stance_time_schedule", "stance time", "s",
                lambda t: 0 < t <= 1.0, "> 0 and <= 1 s", src))
        if self.flat_landing_speed_schedule is not None:
            object.__setattr__(self, "flat_landing_speed_schedule", _schedule_pairs(
                self.flat_landing_speed_schedule, "flat_landing_speed_schedule",
                "landing speed", "m/s", lambda v: 0 <= v <= 10.0, ">= 0 and <= 10 m/s", src))
        if not isinstance(self.replan_stance, bool):
            raise ConfigError("template.replan_stance", self.replan_stance,
                              "must be true or false", src)
        if self.first_stance_leg not in LEGS:
            raise ConfigError("template.first_stance_leg", self.first_stance_leg,
                              f"one of {', '.join(LEGS)}", src)

    @property
    def z_apex_des(self) -> float:
        """Absolute desired apex height z_apex,des = z_floor + Delta z_apex,des [m] (15)."""
        return self.z_floor + self.apex_height


def _schedule_pairs(schedule, key: str, what: str, unit: str, value_ok, value_range: str,
                    source: str | None) -> tuple[tuple[float, float], ...]:
    """``template.<key>``, a schedule over the speed, checked (at least one (speed [m/s],
    value [unit]) pair, speeds >= 0 and increasing, each value ``value_ok``) as a tuple of
    float pairs."""
    allowed = (f"a list of [speed m/s, {what} {unit}] pairs, speeds >= 0 and increasing, "
               f"{what}s {value_range}")
    rows = list(schedule) if isinstance(schedule, (list, tuple)) else None
    if not rows:
        raise ConfigError(f"template.{key}", schedule, allowed, source)
    last = -math.inf
    for row in rows:
        ok = isinstance(row, (list, tuple)) and len(row) == 2 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in row)
        if not ok or not (row[0] >= 0 and row[0] > last and value_ok(row[1])):
            raise ConfigError(f"template.{key}", schedule, allowed, source)
        last = row[0]
    return tuple((float(v), float(t)) for v, t in rows)


@dataclass(frozen=True)
class ControllerConfig:
    """A loaded controller file: template parameters, the raw ``[wbc]`` table and, for the
    Raibert baseline, its ``[raibert]`` gains."""

    name: str
    template: TemplateParams
    wbc: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    raibert: RaibertParams | None = None

    @property
    def kind(self) -> str:
        """The template the loop builds: "bid" (:class:`~bid_wbc.template.BidPlanner`) or
        "raibert" (:class:`~bid_wbc.baseline.RaibertPlanner`)."""
        return "bid" if self.raibert is None else "raibert"


_FLOAT_KEYS = {
    "mass": dict(strict_min=True, minimum=0.0),
    "gravity": dict(strict_min=True, minimum=0.0),
    "z_floor": dict(),
    "apex_height": dict(strict_min=True, minimum=0.0),
    "touchdown_height": dict(strict_min=True, minimum=0.0),
    "stance_time": dict(strict_min=True, minimum=0.0),
    "sway_offset": dict(minimum=0.0),
    "apex_td_min": dict(strict_min=True, minimum=0.0),
    "swing_height": dict(minimum=0.0),
    "foot_spacing": dict(minimum=0.0),
    "min_flight_time": dict(minimum=0.0),
    "command_accel": dict(strict_min=True, minimum=0.0, maximum=1000.0),
    "command_yaw_accel": dict(strict_min=True, minimum=0.0, maximum=1000.0),
    "command_time_constant": dict(strict_min=True, minimum=0.0, maximum=1000.0),
    "path_error_max": dict(strict_min=True, minimum=0.0, maximum=10.0),
    "velocity_error_max": dict(strict_min=True, minimum=0.0, maximum=100.0),
    "sensed_foot_tolerance": dict(minimum=0.0, maximum=10.0),
    "swing_landing_speed": dict(minimum=0.0, maximum=10.0),
    "flat_landing_speed": dict(minimum=0.0, maximum=10.0),
    "landing_leg_margin": dict(minimum=0.0, maximum=10.0),
    "obstacle_apex_height": dict(strict_min=True, minimum=0.0, maximum=10.0),
    "obstacle_foothold_margin": dict(minimum=0.0, maximum=1.0),
    "reach_forward": dict(minimum=0.0, maximum=10.0),
    "reach_inward": dict(minimum=0.0, maximum=10.0),
    "reach_outward": dict(minimum=0.0, maximum=10.0),
}
_REQUIRED = ("mass", "apex_height", "touchdown_height", "stance_time", "sway_offset", "apex_td_min")


def _template_values(table: dict, keys, required, source: str | None) -> dict[str, Any]:
    """The float ``keys`` of a ``[template]`` table (``required`` ones must be there, others
    default) and ``first_stance_leg``, validated."""
    defaults = TemplateParams()
    values: dict[str, Any] = {}
    for key in keys:
        values[key] = number(table, key, "template", source,
                             default=None if key in required else getattr(defaults, key),
                             required=key in required, **_FLOAT_KEYS[key])
    leg = table.get("first_stance_leg", defaults.first_stance_leg)
    if not isinstance(leg, str):
        raise ConfigError("template.first_stance_leg", leg, "must be a string", source)
    values["first_stance_leg"] = leg
    return values


def template_from_table(table: dict, source: str | None = None) -> TemplateParams:
    """Validate a ``[template]`` table and build :class:`TemplateParams`."""
    check_keys(table, set(_FLOAT_KEYS) | {"cmp_nodes", "first_stance_leg", "gait", "replan_stance",
                                          "stance_time_schedule",
                                          "flat_landing_speed_schedule"},
               "template", source)
    defaults = TemplateParams()
    values = _template_values(table, _FLOAT_KEYS, _REQUIRED, source)
    if "gait" in table and not isinstance(table["gait"], str):
        raise ConfigError("template.gait", table["gait"], "must be a string", source)
    nodes = table.get("cmp_nodes", defaults.cmp_nodes)
    if isinstance(nodes, bool) or not isinstance(nodes, int):
        raise ConfigError("template.cmp_nodes", nodes, "must be an integer from 6 to 200", source)
    values["cmp_nodes"] = nodes
    values["gait"] = table.get("gait", defaults.gait)
    values["replan_stance"] = table.get("replan_stance", defaults.replan_stance)
    values["stance_time_schedule"] = table.get("stance_time_schedule")
    values["flat_landing_speed_schedule"] = table.get("flat_landing_speed_schedule")
    return TemplateParams(source=source, **values)


def raibert_template_from_table(table: dict, raibert: RaibertParams,
                                source: str | None = None) -> TemplateParams:
    """Validate the ``[template]`` table of a Raibert controller (only the keys it shares with
    BID, :data:`bid_wbc.baseline.params.RAIBERT_TEMPLATE_KEYS`) and build
    :class:`TemplateParams` for the loop: the leg touches down at its rest length, so
    ``touchdown_height = raibert.leg_length`` (the touch-down height of a hop in place) and
    ``apex_td_min = apex_height - leg_length``; the gait is alternating."""
    from .baseline.params import RAIBERT_TEMPLATE_KEYS, RAIBERT_TEMPLATE_REQUIRED

    check_keys(table, set(RAIBERT_TEMPLATE_KEYS), "template", source)
    floats = [key for key in _FLOAT_KEYS if key in RAIBERT_TEMPLATE_KEYS]
    values = _template_values(table, floats, RAIBERT_TEMPLATE_REQUIRED, source)
    raibert.check(values["mass"], values["gravity"], values["apex_height"])
    return TemplateParams(source=source, touchdown_height=raibert.leg_length,
                          apex_td_min=values["apex_height"] - raibert.leg_length, **values)


def load_controller(name_or_path: str | Path = "paper") -> ControllerConfig:
    """Load a controller by shipped name (``paper``, ``raibert``) or by path to a TOML file; a
    file with a ``[raibert]`` table is a Raibert baseline controller."""
    path = resolve("controllers", name_or_path)
    source = str(path)
    data = read_toml(path)
    check_keys(data, {"template", "wbc", "description", "raibert"}, "controller", source)
    table = take_table(data, "template", source)
    raibert = None
    if "raibert" in data:
        from .baseline.params import raibert_from_table

        raibert = raibert_from_table(take_table(data, "raibert", source), source)
        template = raibert_template_from_table(table, raibert, source)
    else:
        template = template_from_table(table, source)
    wbc = take_table(data, "wbc", source, required=False)
    return ControllerConfig(name=path.stem, template=template, wbc=wbc, path=path,
                            raibert=raibert)
