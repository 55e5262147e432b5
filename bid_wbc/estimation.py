"""Estimators: from a plant's :class:`~bid_wbc.sim.plant.Measurement` to the
:class:`RobotState` the template and the tracker work from.

* :class:`PointMassEstimator`: the paper's robot measures its CoM directly (``q``, ``v`` of its
  translation root); its massless feet are where the tracker put them (measured only on
  terrain, where they land on the ground).
* :class:`PinocchioEstimator`: every floating-base robot; Pinocchio runs once a tick on the
  measured ``q``, ``v`` (:class:`~bid_wbc.wbc.state.WbcState`, which the whole-body QP reads
  too) and gives the CoM state, the sole centres and the torso's rotation.
* :class:`NoisyEstimator` (a fault model, :mod:`bid_wbc.sim.faults`): wraps either; the template
  and the tracker see the CoM state with noise and bias, the log keeps the true one.
"""
from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
import pinocchio as pin

from .floats import new_named_tuple as _new
from .sim.faults import MeasurementError
from .sim.plant import Measurement


class RobotState(NamedTuple):
    """What the controller knows of the robot at the start of a tick.

    Attributes:
        com_pos, com_vel: (3,) CoM position [m] and velocity [m/s] (as estimated: with a fault
            model, off the truth).
        feet: (2, 3) measured foot positions [m] (sole centres), or None where the feet are the
            template's own (the point mass on the flat floor).
        foot_contact: (2,) sensed contact flags, or None where touch-down is the paper's CoM
            event (the point mass on the flat floor).
        measurement: the plant's measurement the state was estimated from (true, uncorrupted).
        true_com_pos, true_com_vel: (3,) the true CoM state (the log's ``com_pos``,
            ``com_vel``); the same arrays as ``com_pos``, ``com_vel`` without a fault model.
        true_feet: (2, 3) where the measured feet really are [m] (None with ``feet``).
    """

    com_pos: np.ndarray
    com_vel: np.ndarray
    feet: np.ndarray | None
    foot_contact: np.ndarray | None
    measurement: Measurement
    true_com_pos: np.ndarray
    true_com_vel: np.ndarray
    true_feet: np.ndarray | None




class Estimator(Protocol):
    """Turns a measurement into a :class:`RobotState` (once a tick)."""

    def estimate(self, measurement: Measurement) -> RobotState:
        """The state at the measurement's time."""

    def shifted(self, measurement: Measurement, pos_offset: np.ndarray,
                vel_offset: np.ndarray) -> Measurement:
        """``measurement`` as if the CoM were off by ``pos_offset`` [m], ``vel_offset`` [m/s]."""


class PointMassEstimator:
    """The point mass: ``q``, ``v`` are the CoM state.  ``sensed`` (terrain): its feet and
    contacts are measured (``Measurement.feet``, ``foot_contact``); else the template's CoM
    event and feet rule."""

    def __init__(self, sensed: bool = False):
        self.sensed = bool(sensed)

    def estimate(self, measurement: Measurement) -> RobotState:
        com_pos, com_vel = measurement.q, measurement.v
        if self.sensed:
            feet, contact = measurement.feet, measurement.foot_contact
        else:
            feet = contact = None
        # RobotState(...) without the NamedTuple's Python-level __new__ (once a tick)
        return _new(RobotState, (com_pos, com_vel, feet, contact, measurement, com_pos, com_vel,
                                 feet))

    def shifted(self, measurement: Measurement, pos_offset: np.ndarray,
                vel_offset: np.ndarray) -> Measurement:
        """The CoM state off by the offsets; the massless feet stay where they are."""
        return measurement._replace(q=measurement.q + pos_offset, v=measurement.v + vel_offset)

    def true_com_state(self, measurement: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """The CoM position [m] and velocity [m/s] of an uncorrupted measurement."""
        return measurement.q, measurement.v

    def feet_offset(self, pos_offset: np.ndarray) -> np.ndarray:
        """How far the estimated feet are off the true ones [m]: not at all (massless feet
        are placed, not measured)."""
        return np.zeros(3)


class PinocchioEstimator:
    """A floating-base robot: Pinocchio on the measured ``q``, ``v`` through ``state`` (a
    :class:`~bid_wbc.wbc.state.WbcState` with the foot frames registered), the sole centres
    ``foot_frames`` and the contacts as the plant senses them."""

    def __init__(self, state, foot_frames: tuple[str, str]):
        self.state = state
        self.foot_frames = tuple(foot_frames)
        self._truth = None  # Pinocchio data for the true CoM state (runs with faults only)

    def estimate(self, measurement: Measurement) -> RobotState:
        state = self.state
        state.update(measurement.q, measurement.v)
        com_pos, com_vel = state.com, state.com_velocity
        feet = state.frame_positions(self.foot_frames)
        return _new(RobotState, (com_pos, com_vel, feet, measurement.foot_contact, measurement,
                                 com_pos, com_vel, feet))

    def shifted(self, measurement: Measurement, pos_offset: np.ndarray,
                vel_offset: np.ndarray) -> Measurement:
        """The floating base moved by ``pos_offset`` [m] and its linear velocity changed by
        ``vel_offset`` [m/s] (world frame): every body moves with it, so the CoM state is off by
        exactly these offsets (and the feet by ``pos_offset``)."""
        q, v = measurement.q.copy(), measurement.v.copy()
        q[:3] += pos_offset
        rotation = pin.XYZQUATToSE3(q[:7]).rotation
        v[:3] += rotation.T @ vel_offset  # the base's linear velocity is in the base frame
        return measurement._replace(q=q, v=v)

    def true_com_state(self, measurement: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """The CoM position [m] and velocity [m/s] of the true measurement (Pinocchio on its
        own data: the estimated state is not touched)."""
        model = self.state.robot.model
        if self._truth is None:
            self._truth = model.createData()
        com = pin.centerOfMass(model, self._truth, measurement.q, measurement.v)
        return np.array(com), np.array(self._truth.vcom[0])

    def feet_offset(self, pos_offset: np.ndarray) -> np.ndarray:
        """The measured feet move with the base: off by ``pos_offset`` [m]."""
        return pos_offset


class NoisyEstimator:
    """A fault model around an estimator: the CoM state it gives is off by
    :class:`~bid_wbc.sim.faults.MeasurementError`'s offsets of each tick (bias and noise); the
    state's ``true_*`` fields hold the truth."""

    def __init__(self, inner, error: MeasurementError):
        self.inner = inner
        self.error = error

    def estimate(self, measurement: Measurement) -> RobotState:
        inner = self.inner
        true_pos, true_vel = inner.true_com_state(measurement)
        pos_offset, vel_offset = self.error.offsets()
        seen = inner.estimate(inner.shifted(measurement, pos_offset, vel_offset))
        true_feet = None if seen.feet is None else seen.feet - inner.feet_offset(pos_offset)
        return seen._replace(measurement=measurement, true_com_pos=true_pos,
                             true_com_vel=true_vel, true_feet=true_feet)

    def __getattr__(self, name):
        return getattr(self.inner, name)
