"""The ``[drake]`` table of ``robot.toml``: :class:`DrakeSettings` and its parser.

How the Drake plant (:mod:`bid_wbc.sim.drake_plant`) simulates a robot: the discrete
MultibodyPlant's time step, the contact approximation, the compliant point contact of the sole
spheres (stiffness, Hunt & Crossley dissipation, radius) and the friction.  Every key is
optional; :func:`_drake_settings` checks each key and value (errors name ``drake.<key>``).  The
table is read without Drake installed (only the plant needs the ``drake`` extra).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError
from ..tomlio import check_keys, number

APPROXIMATIONS = ("lagged", "similar", "sap")
"""Drake's convex discrete contact approximations (``DiscreteContactApproximation``; the
deprecated TAMSI is not offered)."""


@dataclass(frozen=True)
class DrakeSettings:
    """The ``[drake]`` table of ``robot.toml``: how the Drake plant simulates the robot.

    Attributes:
        timestep: the discrete MultibodyPlant's step [s]; the control period must be a whole
            multiple of it.
        friction: Coulomb friction of the sole spheres on the ground [-] (None: the
            ``[mujoco]`` table's ``friction``, so that both engines have the same ground).
        approximation: Drake's discrete contact approximation, "lagged" (Drake's default),
            "similar" or "sap".
        point_stiffness: stiffness of one sphere-ground contact [N/m] (the series combination of
            the sphere's and the ground's, each given twice this).
        dissipation: Hunt & Crossley dissipation [s/m] ("lagged", "similar"; the normal force is
            k x (1 + d x_dot)).
        relaxation_time: the Kelvin-Voigt dissipation time constant of "sap" [s].
        stiction_tolerance: the regularised friction's largest sticking slip speed [m/s]
            ("lagged", "similar").
        contact_radius: radius of the sphere at each contact point [m]; its bottom is the point.
    """

    timestep: float = 0.001
    friction: float | None = None
    approximation: str = "lagged"
    point_stiffness: float = 1.0e6
    dissipation: float = 5.0
    relaxation_time: float = 0.002
    stiction_tolerance: float = 1.0e-4
    contact_radius: float = 0.005


_KEYS = {"timestep", "friction", "approximation", "point_stiffness", "dissipation",
         "relaxation_time", "stiction_tolerance", "contact_radius"}


def _drake_settings(table: dict, source: str, friction: float) -> DrakeSettings:
    """The ``[drake]`` table; ``friction``: the default (the ``[mujoco]`` friction)."""
    defaults = DrakeSettings()
    check_keys(table, _KEYS, "drake", source)

    def positive(key):
        return number(table, key, "drake", source, default=getattr(defaults, key), minimum=0.0,
                      strict_min=True)

    approximation = table.get("approximation", defaults.approximation)
    if approximation not in APPROXIMATIONS:
        raise ConfigError("drake.approximation", approximation,
                          f"one of {', '.join(APPROXIMATIONS)}", source)
    return DrakeSettings(
        timestep=positive("timestep"),
        friction=number(table, "friction", "drake", source, default=friction, minimum=0.0,
                        strict_min=True),
        approximation=approximation,
        point_stiffness=positive("point_stiffness"),
        dissipation=number(table, "dissipation", "drake", source, default=defaults.dissipation,
                           minimum=0.0),
        relaxation_time=number(table, "relaxation_time", "drake", source,
                               default=defaults.relaxation_time, minimum=0.0),
        stiction_tolerance=positive("stiction_tolerance"),
        contact_radius=positive("contact_radius"))
