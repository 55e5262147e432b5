"""Controller configuration: the template's design parameters (and the raw ``[wbc]`` table).

A controller file ``controllers/<name>.toml`` holds::

    [template]
    mass = 50.0              # m [kg]
    gravity = 9.81           # g [m/s^2]
    z_floor = 0.0            # floor height [m]
    apex_height = 1.1        # Delta z_apex,des [m] (15)
    touchdown_height = 1.0   # Delta z_TD,des [m] (7)
    stance_time = 0.15       # T_s [s]
    sway_offset = 0.06       # Delta x_com,TD [m] (Sec. III-G), <= touchdown_height / 4
    apex_td_min = 0.05       # Delta_apex,TD,min [m] (7)
    cmp_nodes = 16           # Gauss-Legendre nodes of the focusing cost (21)-(27)
    swing_height = 0.15      # lift height of the swing-foot splines [m]
    first_stance_leg = "left"
    gait = "alternating"     # or "two_feet": both feet are the stance (multibody robots)
    foot_spacing = 0.2       # two_feet: lateral distance between the feet [m]
    min_flight_time = 0.05   # sensed touch-down (multibody): ignored before this flight time [s]
    replan_stance = false    # replan the rest of each stance every tick (Sec. III-F), see
                             # bid_wbc.template.replan

    [wbc]                    # whole-body QP settings, read by bid_wbc.wbc
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ConfigError
from .resources import resolve
from .tomlio import check_keys, number, read_toml, take_table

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


@dataclass(frozen=True)
class ControllerConfig:
    """A loaded controller file: template parameters and the raw ``[wbc]`` table."""

    name: str
    template: TemplateParams
    wbc: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None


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
}
_REQUIRED = ("mass", "apex_height", "touchdown_height", "stance_time", "sway_offset", "apex_td_min")


def template_from_table(table: dict, source: str | None = None) -> TemplateParams:
    """Validate a ``[template]`` table and build :class:`TemplateParams`."""
    check_keys(table, set(_FLOAT_KEYS) | {"cmp_nodes", "first_stance_leg", "gait", "replan_stance"},
               "template", source)
    defaults = TemplateParams()
    values: dict[str, Any] = {}
    for key, bounds in _FLOAT_KEYS.items():
        values[key] = number(table, key, "template", source,
                             default=None if key in _REQUIRED else getattr(defaults, key), **bounds)
    for key in ("first_stance_leg", "gait"):
        if key in table and not isinstance(table[key], str):
            raise ConfigError(f"template.{key}", table[key], "must be a string", source)
    nodes = table.get("cmp_nodes", defaults.cmp_nodes)
    if isinstance(nodes, bool) or not isinstance(nodes, int):
        raise ConfigError("template.cmp_nodes", nodes, "must be an integer from 6 to 200", source)
    values["cmp_nodes"] = nodes
    leg = table.get("first_stance_leg", defaults.first_stance_leg)
    values["first_stance_leg"] = leg
    values["gait"] = table.get("gait", defaults.gait)
    values["replan_stance"] = table.get("replan_stance", defaults.replan_stance)
    return TemplateParams(source=source, **values)


def load_controller(name_or_path: str | Path = "paper") -> ControllerConfig:
    """Load a controller by shipped name (``paper``) or by path to a TOML file."""
    path = resolve("controllers", name_or_path)
    source = str(path)
    data = read_toml(path)
    check_keys(data, {"template", "wbc", "description"}, "controller", source)
    template = template_from_table(take_table(data, "template", source), source)
    wbc = take_table(data, "wbc", source, required=False)
    return ControllerConfig(name=path.stem, template=template, wbc=wbc, path=path)
