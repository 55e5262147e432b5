"""The BID controller as a Drake system: :class:`BidWbcController`, a ``LeafSystem`` from the
robot's state to its joint torques, for diagrams of one's own (``examples/drake_biped3d.py``).

Needs the ``drake`` extra (``pip install -e '.[drake]'``).

>>> builder = DiagramBuilder()
>>> robot = add_robot(builder, load_robot("biped3d"), visual=True)      # bid_wbc.sim.drake_model
>>> controller = builder.AddSystem(BidWbcController(robot.plant, "biped3d_hop", scenario,
...                                                 RunOptions(robot="biped3d")))
>>> controller.connect(builder)   # state, contact results in; torques to the actuation port

The controller is the run's: the estimator, the template and the tracker come from
:func:`bid_wbc.assembly.build_controller`, which builds them as ``simulate`` does for
``RunOptions(engine="drake")`` (same robot, posture, initial feet, settings), and one update
is the run loop's tick (:func:`bid_wbc.run.run_loop`): the joystick command, the estimate, the
template step, the tracker's torques, the joystick's integration.

Ports:

* ``state`` (input): the MultibodyPlant's state x = [q, v] (``plant.get_state_output_port()``).
* ``contact_results`` (input, abstract): the plant's ``ContactResults``
  (``plant.get_contact_results_output_port()``), the feet's contact flags and forces; or
  ``foot_contact`` (input, 2 numbers, > 0.5 a contact) for flags of one's own.  One of them
  must be connected.
* ``joystick`` (input, optional): [vx, vy, yaw_rate] (m/s in the heading frame, rad/s); not
  connected: the scenario's joystick schedule.
* ``torques`` (output): the actuation vector (Drake's actuator order), held between updates.

Timing, and why it matches the run loop: the torques are discrete state, computed once per
control period ``dt`` by a periodic discrete update and held.  Drake performs the discrete
updates due at one time simultaneously, so a controller updated at the plant's own step times
would see x_k but its torques would act only from the step after (one period of delay).  The
update of tick k therefore runs half a plant step before time k dt (offset dt - h / 2, h the
plant's step), where the plant's state is already x_k (its step at k dt - h is done) and its
sampled contact results are those of that step; the plant's step at k dt then applies the
torques of tick k, as the run loop does (measure, control, step).  Tick 0 is computed at
initialization (``Simulator.Initialize``) from the initial state.

Determinism: the updates are the only place the wrapped parts change, once per tick, at times
k dt - h / 2 (nothing depends on wall-clock time).  The parts keep their state in Python (the
planner's phase, the QP's warm start), not in the Context: one controller drives one
simulation forward in time (a new simulation needs a new controller).
"""
from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

try:
    from pydrake.common.value import AbstractValue
    from pydrake.multibody.plant import ContactResults
    from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem
except ImportError as exc:  # pragma: no cover - the drake extra is missing
    raise ImportError("bid_wbc.drake needs the drake extra: pip install -e '.[drake]'") from exc

from .assembly import build_controller
from .config import ControllerConfig
from .errors import BidError, ConfigError, NoPlanError
from .run import RunOptions, initial_state, non_finite, prepare_run, run_faults
from .scenario import Scenario
from .sim.drake_model import DrakeStateMap, foot_contacts
from .sim.plant import Measurement, tilt_fall



class Tick(NamedTuple):
    """One recorded tick: time [s], the measured Pinocchio configuration, the CoM [m], the
    template's phase (0 flight, 1 stance) and the torques [N m] (Pinocchio's order)."""

    t: float
    q: np.ndarray
    com_pos: np.ndarray
    phase: int
    tau: np.ndarray


class BidWbcController(LeafSystem):
    """The BID controller (template + whole-body QP) of a run, as a Drake ``LeafSystem``.

    Args:
        plant: the finalized ``MultibodyPlant`` the robot is in (e.g.
            :func:`bid_wbc.sim.drake_model.add_robot`'s).
        controller: a controller name, TOML path or :class:`~bid_wbc.config.ControllerConfig`.
        scenario: a :class:`~bid_wbc.scenario.Scenario` or its name (default "default"): the
            control period, the initial state (:meth:`initial_state`) and, when the joystick
            port is not connected, the joystick schedule.  Its pushes are the diagram's own
            business (not applied here).
        options: :class:`~bid_wbc.run.RunOptions` (its ``robot`` names the robot in
            ``plant``); no fault models.
        record: keep each tick's time, configuration, CoM, phase and torques (:attr:`history`).

    Attributes:
        robot: the robot (Pinocchio model, with the controller's posture).
        dt: the control period [s].
        state_map: the :class:`~bid_wbc.sim.drake_model.DrakeStateMap` of ``plant``.
        parts: the :class:`~bid_wbc.assembly.RunParts` (estimator, template, tracker).
        ticks: the ticks computed so far.
        fell: why the controller stopped (no plan, non-finite torques, the torso tilted over),
            or None; it then holds zero torques.
        history: with ``record``: a list of :class:`Tick` (t, q, com_pos, phase, tau), one per
            tick.
    """

    def __init__(self, plant, controller: ControllerConfig | str = "biped3d_hop",
                 scenario: Scenario | str | None = None, options: RunOptions | None = None,
                 record: bool = False):
        super().__init__()
        options = replace(options or RunOptions(robot="biped3d"), engine="drake")
        controller, scenario, options = prepare_run(controller, scenario, options)
        if run_faults(scenario, options).active:
            raise ConfigError("faults", "active", "the Drake controller system runs without "
                              "fault models (noise, bias, delay, mass error, floor change)")
        com_pos, joystick = initial_state(controller, scenario)
        self.parts = build_controller(controller, scenario, options, joystick, com_pos)
        self.robot = robot = self.parts.robot
        self.scenario, self.controller = scenario, controller
        self.dt = scenario.dt
        self._q0 = robot.configuration_from_com(com_pos)
        self._v0 = robot.velocity_from_com(scenario.com_vel)

        if not plant.HasBodyNamed(robot.root_link):
            raise ConfigError("plant", robot.root_link, f"the plant has no body of robot "
                              f"{robot.name!r} (its root link)")
        instance = plant.GetBodyByName(robot.root_link).model_instance()
        self.plant = plant
        self.state_map = DrakeStateMap(robot, plant, instance)
        self._foot_indices = tuple(int(plant.GetBodyByName(link, instance).index())
                                   for link in robot.foot_links)
        step = plant.time_step()
        if not step > 0:
            raise ConfigError("plant", "continuous", "a discrete MultibodyPlant (time_step > 0)")
        ratio = self.dt / step
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ConfigError("dt", self.dt, f"a whole multiple of the plant's step {step:g} s")
        self._half_step = 0.5 * step

        n_u = plant.num_actuators()
        self._state_port = self.DeclareVectorInputPort("state",
                                                       BasicVector(plant.num_multibody_states()))
        self._contact_port = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self._flags_port = self.DeclareVectorInputPort("foot_contact", BasicVector(2))
        self._joystick_port = self.DeclareVectorInputPort("joystick", BasicVector(3))
        index = self.DeclareDiscreteState(n_u)
        self.DeclareStateOutputPort("torques", index)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(self.dt, self.dt - self._half_step, self._update)

        self.ticks = 0
        self.fell: str | None = None
        self.record = bool(record)
        self.history: list[Tick] = []
        self._zeros = np.zeros(robot.n_actuated)

    # ------------------------------------------------------------------ wiring
    def initial_state(self) -> np.ndarray:
        """The plant's initial state x0 (the run's: the CoM at the scenario's start, the
        posture's joints, the scenario's CoM velocity): ``plant.SetPositionsAndVelocities``."""
        return self.state_map.to_drake(self._q0, self._v0)

    def connect(self, builder, plant=None) -> None:
        """Connect the plant's state and contact results to this controller and its torques to
        the plant's actuation input (``plant``: default the one given to the constructor)."""
        plant = plant or self.plant
        builder.Connect(plant.get_state_output_port(), self._state_port)
        builder.Connect(plant.get_contact_results_output_port(), self._contact_port)
        builder.Connect(self.get_output_port(0), plant.get_actuation_input_port())

    def tick_of(self, time: float) -> int:
        """The control tick whose update runs at ``time`` [s] (k dt - h / 2; 0 at
        initialization)."""
        return max(0, int(round((time + self._half_step) / self.dt)))

    def close(self) -> None:
        """Release the wrapped parts (the QP solver's objects): a Drake diagram keeps the
        Python systems it owns alive to the interpreter's exit, and the bindings of ProxQP
        report its objects as leaked there.  The controller computes no tick after this."""
        self.parts = None
        self.fell = self.fell or "closed"

    # ------------------------------------------------------------------ the tick
    def _measurement(self, context) -> Measurement:
        q, v = self.state_map.to_pinocchio(self._state_port.Eval(context))
        if self._flags_port.HasValue(context):
            flags = np.asarray(self._flags_port.Eval(context)) > 0.5
            force = np.zeros((2, 3))
        elif self._contact_port.HasValue(context):
            flags, force = foot_contacts(self._contact_port.Eval(context), self._foot_indices)
        else:
            raise ConfigError("contact_results", None, "connect the plant's contact results "
                              "(or foot_contact flags) to BidWbcController")
        return Measurement(q, v, flags, force)

    def _update(self, context, discrete_state) -> EventStatus:
        k = self.tick_of(context.get_time())
        torques = self.torques(k, self._measurement(context), self._typed(context, k * self.dt))
        discrete_state.get_mutable_vector(0).SetFromVector(self.state_map.to_actuation(torques))
        return EventStatus.Succeeded()

    def _typed(self, context, t: float) -> tuple[float, float, float]:
        if self._joystick_port.HasValue(context):
            vx, vy, yaw_rate = np.asarray(self._joystick_port.Eval(context), dtype=float)
            return float(vx), float(vy), float(yaw_rate)
        return self.scenario.joystick.at(t)

    def torques(self, k: int, measurement: Measurement,
                typed: tuple[float, float, float]) -> np.ndarray:
        """The joint torques [N m] (Pinocchio's actuated-joint order) of tick ``k`` (time
        k dt) from ``measurement`` and the typed joystick (vx, vy, yaw_rate): one tick of the
        run loop.  Called once per tick, in order (the parts keep their state)."""
        if self.fell is not None:
            return self._zeros
        t = k * self.dt
        parts, joystick = self.parts, self.parts.template.joystick
        joystick.command(typed[:2], typed[2])
        try:
            state = parts.estimator.estimate(measurement)
            command = parts.template.step(t, state)
            output = parts.tracker.command(t, state, command)
        except BidError as exc:
            why = exc.reason if isinstance(exc, NoPlanError) else str(exc)
            self.fell = f"t = {t:.3f} s: {why}"
            return self._zeros
        if non_finite(command, output):
            self.fell = f"t = {t:.3f} s: non-finite force, torque or foot target"
            return self._zeros
        tilted = tilt_fall(measurement.q) if self.robot.root_joint == "free_flyer" else None
        if tilted is not None:
            self.fell = f"t = {t:.3f} s: {tilted}"
            return self._zeros
        joystick.integrate(self.dt)
        self.ticks = k + 1
        if self.record:
            self.history.append(Tick(t, measurement.q, state.true_com_pos.copy(),
                                     int(command.phase), np.array(output.tau)))
        return output.tau
