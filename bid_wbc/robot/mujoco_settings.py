"""The ``[mujoco]`` table of ``robot.toml``: :class:`MujocoSettings` and its parser.

How the MuJoCo plant (:mod:`bid_wbc.sim.mujoco_model`) simulates a robot: time step, contact
friction and impedance, integrator, friction cone.  :func:`_mujoco_settings` checks every key and
value of the table (errors name ``mujoco.<key>``).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError
from ..tomlio import check_keys, finite_float, number

INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
CONES = ("pyramidal", "elliptic")


@dataclass(frozen=True)
class MujocoSettings:
    """The ``[mujoco]`` table of ``robot.toml``: how the MuJoCo plant simulates the robot.

    Attributes:
        timestep: MuJoCo step [s]; the control period must be a whole multiple of it.
        friction: sliding friction coefficient of the feet and the floor [-].
        solref: contact (timeconst [s], dampratio [-]) (or (-stiffness, -damping)).
        solimp: contact impedance (dmin, dmax, width [m][, midpoint, power]).
        integrator: one of MuJoCo's integrators ("Euler", "RK4", "implicit", "implicitfast").
        cone: friction cone, "pyramidal" or "elliptic".
        impratio: ratio of MuJoCo's frictional to normal constraint impedance [-]; > 1 makes
            friction harder (with the default 1 a loaded foot creeps sideways: soft contacts
            let it slide in proportion to the tangential force).
    """

    timestep: float = 0.001
    friction: float = 0.8
    solref: tuple[float, ...] = (0.01, 1.0)
    solimp: tuple[float, ...] = (0.9, 0.95, 0.001)
    integrator: str = "implicitfast"
    cone: str = "pyramidal"
    impratio: float = 1.0


def _numbers(table: dict, key: str, default: tuple[float, ...], sizes: tuple[int, ...],
             source: str) -> tuple[float, ...]:
    if key not in table:
        return default
    value = table[key]
    field_name = f"mujoco.{key}"
    if not isinstance(value, list) or len(value) not in sizes:
        raise ConfigError(field_name, value, f"a list of {' or '.join(map(str, sizes))} numbers",
                          source)
    return tuple(finite_float(x, f"{field_name}[{i}]", source) for i, x in enumerate(value))


def _mujoco_settings(table: dict, source: str) -> MujocoSettings:
    defaults = MujocoSettings()
    check_keys(table, {"timestep", "friction", "solref", "solimp", "integrator", "cone",
                       "impratio"}, "mujoco", source)
    timestep = number(table, "timestep", "mujoco", source, default=defaults.timestep, minimum=0.0,
                      strict_min=True)
    friction = number(table, "friction", "mujoco", source, default=defaults.friction, minimum=0.0,
                      strict_min=True)
    solref = _numbers(table, "solref", defaults.solref, (2,), source)
    if not (all(x > 0 for x in solref) or all(x < 0 for x in solref)):
        raise ConfigError("mujoco.solref", list(solref), "[timeconst > 0, dampratio > 0] or "
                          "[-stiffness < 0, -damping < 0]", source)
    solimp = _numbers(table, "solimp", defaults.solimp, (3, 5), source)
    if not (0 < solimp[0] <= solimp[1] < 1 and solimp[2] > 0):
        raise ConfigError("mujoco.solimp", list(solimp), "[dmin, dmax, width(, midpoint, power)] "
                          "with 0 < dmin <= dmax < 1 and width > 0", source)
    integrator = table.get("integrator", defaults.integrator)
    if integrator not in INTEGRATORS:
        raise ConfigError("mujoco.integrator", integrator, f"one of {', '.join(INTEGRATORS)}",
                          source)
    cone = table.get("cone", defaults.cone)
    if cone not in CONES:
        raise ConfigError("mujoco.cone", cone, f"one of {', '.join(CONES)}", source)
    impratio = number(table, "impratio", "mujoco", source, default=defaults.impratio,
                      minimum=1.0)
    return MujocoSettings(timestep=timestep, friction=friction, solref=solref, solimp=solimp,
                          integrator=integrator, cone=cone, impratio=impratio)
