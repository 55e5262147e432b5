"""What runs together, stated once: the plant, estimator, template and tracker of a run.

:func:`check_combination` holds every compatibility rule (which robots the loop simulates, which
tracker and template each plant takes, the template's mass and the ``[wbc]`` settings);
:func:`bid_wbc.validation.check_run` calls it before anything runs, and so do the CLI and the
sweeps through it.  :func:`build_run` then builds the parts, with the run's fault models as
wrappers (:class:`~bid_wbc.estimation.NoisyEstimator`,
:class:`~bid_wbc.sim.faults.DelayedPlant`) and plant settings (mass error, moving floor).

* The point mass (robots with massless legs, or no robot description): the exact
  :class:`~bid_wbc.sim.PointMassBiped`, the CoM measured directly, one of the force laws of
  :mod:`bid_wbc.tracking`; BID or the Raibert baseline.
* A floating-base robot with ``rigid_foot`` feet: MuJoCo (:class:`~bid_wbc.sim.mujoco_plant.
  MujocoPlant`) or, with ``RunOptions(engine="drake")``, Drake
  (:class:`~bid_wbc.sim.drake_plant.DrakePlant`), Pinocchio's estimate, the whole-body QP; BID
  or the Raibert baseline (:class:`~bid_wbc.baseline.multibody.RaibertMultibodyPlanner`,
  alternating legs).

:func:`build_controller` builds the same estimator, template and tracker without a plant (for a
controller that another simulator drives: :class:`bid_wbc.drake.BidWbcController`).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .config import ControllerConfig
from .errors import ConfigError
from .estimation import NoisyEstimator, PinocchioEstimator, PointMassEstimator
from .sim.faults import DelayedPlant, DelayLine, Faults, MeasurementError
from .sim.ground import PlantGround
from .templates import BidTemplate, RaibertTemplate
from .terrain import flat as flat_terrain
from .trackers import MultibodyTracker, PointMassTracker

POINT_MASS_ROBOT = "point_mass_biped"
TERRAIN_LEG_LIMIT = 2.0
"""On terrain the point mass falls when a stance leg is longer than this many Delta z_TD,des."""
ROOT_JOINTS = {"massless_leg_point_foot": "translation", "rigid_foot": "free_flyer"}
"""The contact models the loop simulates, and the root joint each needs."""


class RunParts(NamedTuple):
    """The pieces of one run: ``robot`` is the multibody robot (None for the point mass); the
    run's ``controller`` and ``scenario`` come along for parts that a user builds from these
    (``simulate(..., plant=..., template=...)``, docs/extending.md)."""

    plant: object
    estimator: object
    template: object
    tracker: object
    robot: object | None
    controller: ControllerConfig
    scenario: object


def wbc_settings(controller: ControllerConfig, strict: bool):
    """The controller's ``[wbc]`` table as :class:`~bid_wbc.wbc.WbcSettings`."""
    from .wbc import WbcSettings

    settings = WbcSettings.from_table(controller.wbc,
                                      str(controller.path) if controller.path else None)
    return settings.with_strict(True) if strict else settings


def controller_robot(robot, settings, controller: ControllerConfig):
    """``robot`` with the posture of the controller's ``[wbc.posture]`` joint angles (itself
    when the table is empty); a joint the robot lacks is a ConfigError naming
    ``wbc.posture.<joint>``."""
    return robot.with_posture(settings.posture, "wbc.posture",
                              str(controller.path) if controller.path else None)


def check_mass(controller: ControllerConfig, robot) -> None:
    """The template plans the CoM force for its mass: it must be the robot's."""
    params = controller.template
    if abs(robot.mass - params.mass) > 1e-6 * params.mass:
        raise ConfigError("template.mass", params.mass,
                          f"must equal the mass of robot {robot.name!r} ({robot.mass:g} kg): the "
                          "template plans the CoM force for this mass", str(controller.path))


def run_robot(options):
    """The robot description of a run (:func:`bid_wbc.robot.load_robot`), or None for the
    point mass without the QP (it needs none)."""
    if options.tracker != "qp" and str(options.robot) == POINT_MASS_ROBOT:
        return None
    from .robot import load_robot

    return load_robot(options.robot)


def check_combination(controller: ControllerConfig, options, robot,
                      scenario_dt: float | None = None) -> None:
    """Every rule of what runs together; a :class:`ConfigError` naming the field otherwise.

    ``robot``: :func:`run_robot`'s; ``scenario_dt``: the control period [s], when known (checked
    against the plant's step).  The loop simulates massless legs on a translation root
    (the point mass: any tracker, BID or Raibert, the alternating gait) and ``rigid_foot``
    feet on a free-flyer root (MuJoCo: the whole-body QP, BID or Raibert on alternating legs,
    the legs' own length).  With the
    QP the ``[wbc]`` table must be valid for the robot and the template's mass the robot's.
    ``options.engine`` "drake" simulates the ``rigid_foot`` robots only, and needs the
    ``drake`` extra.
    """
    source = str(controller.path) if controller.path else None
    multibody = robot is not None and robot.contact_model == "rigid_foot"
    engine = getattr(options, "engine", "mujoco")
    if engine == "drake":
        if not multibody:
            raise ConfigError("engine", engine, "Drake simulates the multibody robots with "
                              f"rigid_foot feet only, not {str(options.robot)!r} (the point "
                              "mass runs in its own exact simulator)")
        from .sim.drake_model import require_drake, substeps_per_period

        require_drake("engine", engine)
    if robot is not None:
        if robot.contact_model not in ROOT_JOINTS:
            raise ConfigError("robot", str(options.robot),
                              f"contact model {robot.contact_model!r} cannot be simulated: the "
                              "loop simulates massless legs (the point mass) and rigid_foot "
                              "robots")
        if robot.root_joint != ROOT_JOINTS[robot.contact_model]:
            raise ConfigError("robot", str(options.robot),
                              f"root_joint {robot.root_joint!r} cannot be simulated with contact "
                              f"model {robot.contact_model!r}: it needs root_joint = "
                              f"{ROOT_JOINTS[robot.contact_model]!r}")
    if multibody:
        if controller.kind == "raibert" and controller.template.gait != "alternating":
            raise ConfigError("template.gait", controller.template.gait,
                              "the Raibert baseline runs alternating legs only", source)
        if options.tracker != "qp":
            raise ConfigError("tracker", options.tracker,
                              f"robot {robot.name!r} (a multibody robot with feet) runs with "
                              "the whole-body QP only (drop --no-qp / --no-projection)")
        if options.max_leg_length is not None:
            raise ConfigError("max_leg_length", options.max_leg_length,
                              "a point-mass option; a multibody robot's legs have their length")
    elif controller.template.gait != "alternating":
        raise ConfigError("template.gait", controller.template.gait,
                          "the point mass has one leg force: only \"alternating\"", source)
    if robot is not None and options.tracker == "qp":
        controller_robot(robot, wbc_settings(controller, options.strict_qp), controller)
        check_mass(controller, robot)
    if engine == "drake" and scenario_dt is not None:
        substeps_per_period(robot, scenario_dt)


def run_terrain(controller: ControllerConfig, scenario, faults: Faults):
    """The template's terrain and the plant's ground of a point-mass run: (None, None) on the
    flat floor without a floor fault (the paper's loop, unchanged); else the scenario's terrain
    (the template's flat floor when it has none) and a :class:`PlantGround` with the floor
    fault of the run's ``faults`` (``floor_height``, ``floor_step``)."""
    terrain = scenario.terrain
    floor_fault = faults.floor_step >= 1 and faults.floor_height != 0.0
    if (terrain is None or terrain.is_flat) and not floor_fault:
        return None, None
    if terrain is None or terrain.is_flat:
        terrain = flat_terrain(controller.template.z_floor)
    return terrain, PlantGround(terrain, faults.floor_height, faults.floor_step)


def build_run(controller: ControllerConfig, scenario, options, joystick, com_pos: np.ndarray,
              faults: Faults, replace: dict | None = None) -> RunParts:
    """The parts of a run that :func:`check_combination` accepted; ``joystick`` is the
    template's, ``com_pos`` [m] the initial CoM, ``faults`` the run's fault models.

    ``replace``: {part name: factory}: each factory gets the parts built so far (a
    :class:`RunParts`) and returns the part that replaces that one (a plant, estimator, template
    or tracker of the user's own); the fault models then wrap what results."""
    robot = run_robot(options)
    mass_scale = 1.0 + faults.mass_error / 100.0
    if robot is not None and robot.contact_model == "rigid_foot":
        plant, estimator, template, tracker, robot = _multibody(
            controller, scenario, options, joystick, com_pos, robot, mass_scale, faults=faults)
    else:
        plant, estimator, template, tracker = _point_mass(
            controller, scenario, options, joystick, com_pos, robot, mass_scale, faults)
        robot = None
    parts = RunParts(plant, estimator, template, tracker, robot, controller, scenario)
    for name, factory in (replace or {}).items():
        if name not in ("plant", "estimator", "template", "tracker"):
            raise ConfigError("replace", name, "one of plant, estimator, template, tracker")
        parts = parts._replace(**{name: factory(parts)})
    if faults.active:
        parts = parts._replace(
            estimator=NoisyEstimator(parts.estimator, MeasurementError(faults)),
            plant=DelayedPlant(parts.plant, DelayLine(faults.delay_ticks,
                                                      horizon=scenario.n_ticks)))
    return parts


def _multibody(controller, scenario, options, joystick, com_pos, robot, mass_scale,
               with_plant=True, faults: Faults | None = None):
    from .template import BidPlanner
    from .template.sole import Sole
    from .wbc.multibody import MultibodyController

    params = controller.template
    settings = wbc_settings(controller, options.strict_qp)
    # the controller's [wbc.posture] angles: the posture task's reference and the first pose
    robot = controller_robot(robot, settings, controller)
    wbc = MultibodyController(robot, settings, params.gravity)
    q0 = robot.configuration_from_com(com_pos)
    v0 = robot.velocity_from_com(scenario.com_vel)
    terrain = scenario.terrain if scenario.terrain is not None \
        and not scenario.terrain.is_flat else None
    plant = None
    if with_plant and getattr(options, "engine", "mujoco") == "drake":
        from .sim.drake_plant import DrakePlant

        plant = DrakePlant(robot, scenario.dt, q0, v0, mass_scale=mass_scale, terrain=terrain)
    elif with_plant:
        from .sim.mujoco_plant import MujocoPlant

        floor = {} if faults is None else dict(floor_height=faults.floor_height,
                                               floor_step=faults.floor_step)
        plant = MujocoPlant(robot, scenario.dt, q0, v0, mass_scale=mass_scale, terrain=terrain,
                            **floor)
    wbc.observe(q0, v0)  # the template's first swing starts where the feet are
    if controller.kind == "raibert":  # on the flat floor only (validation.check_faults)
        from .baseline.multibody import RaibertMultibodyPlanner

        template = RaibertTemplate(RaibertMultibodyPlanner(
            params, controller.raibert, scenario.dt, joystick, foot_start=wbc.foot_positions()))
    else:
        template = BidTemplate(BidPlanner(params, scenario.dt, joystick,
                                          foot_start=wbc.foot_positions(), terrain=terrain,
                                          sole=Sole.of_points(robot.contact_points)))
        if terrain is None and faults is not None and faults.floor_step >= 1 \
                and faults.floor_height != 0.0:
            from .sensed_ground import SensedGroundTemplate

            template = SensedGroundTemplate(template, params.z_floor)
    estimator = PinocchioEstimator(wbc.state, robot.foot_frames)
    return plant, estimator, template, MultibodyTracker(wbc, robot.torque_limits), robot


def build_controller(controller: ControllerConfig, scenario, options, joystick,
                     com_pos: np.ndarray) -> RunParts:
    """The estimator, template and tracker of a multibody run, as :func:`build_run` builds them
    (``plant`` None: another simulator drives them), for a ``rigid_foot`` robot without fault
    models; the robot's initial state is ``robot.configuration_from_com(com_pos)`` and
    ``robot.velocity_from_com(scenario.com_vel)`` (``robot``: the parts' robot, with the
    controller's posture)."""
    robot = run_robot(options)
    if robot is None or robot.contact_model != "rigid_foot":
        raise ConfigError("robot", str(options.robot), "build_controller builds the controller "
                          "of a multibody robot with rigid_foot feet")
    _, estimator, template, tracker, robot = _multibody(
        controller, scenario, options, joystick, com_pos, robot, 1.0, with_plant=False)
    return RunParts(None, estimator, template, tracker, robot, controller, scenario)


def _point_mass(controller, scenario, options, joystick, com_pos, robot, mass_scale, faults):
    from .sim import PointMassBiped
    from .tracking import DirectTracker, ProjectionTracker, WbcTracker

    params = controller.template
    terrain, ground = run_terrain(controller, scenario, faults)
    if controller.kind == "raibert":  # on the flat floor only (validation.check_faults)
        from .baseline import RaibertPlanner

        template = RaibertTemplate(RaibertPlanner(params, controller.raibert, scenario.dt,
                                                  joystick))
    else:
        from .template import BidPlanner

        template = BidTemplate(BidPlanner(params, scenario.dt, joystick, terrain=terrain))
    plant = PointMassBiped(params.mass * mass_scale, params.gravity, com_pos, scenario.com_vel,
                           template.initial_feet, scenario.dt, ground,
                           leg_limit=TERRAIN_LEG_LIMIT * params.touchdown_height)
    if options.tracker == "direct":
        force_law = DirectTracker()
    elif options.tracker == "projection":
        force_law = ProjectionTracker()
    else:
        force_law = WbcTracker(robot, wbc_settings(controller, options.strict_qp), params.mass,
                               params.gravity)
    estimator = PointMassEstimator(sensed=ground is not None)
    return plant, estimator, template, PointMassTracker(force_law, plant.feet_for)
