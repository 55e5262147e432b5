"""What the template commands for one tick: :class:`TemplateOutput`."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .phase import Phase
from .stance import StancePlan


class TemplateOutput(NamedTuple):
    """What the template commands for the tick [t, t + dt].

    ``f_com_des`` (3,) [N]: desired CoM force (28), the tick mean; ``f_leg_des`` (3,) [N]: the
    desired leg force from (1); ``foot_targets`` (2, 3) [m]: the two upcoming foot targets, next
    first, and ``target_legs`` (2,) their legs; ``foot_refs`` (2, 3) [m]: reference position of
    the left and right foot (stance foot held, swing foot on its spline), ``foot_vel`` [m/s] and
    ``foot_acc`` [m/s^2] its analytic derivatives; ``stance_legs``: the feet in stance (both
    with ``gait = "two_feet"``; ``stance_leg`` then alternates as the template's leg does); ``com_td_target`` (3,) [m]: the CoM
    position planned for the next touch-down (in flight: the one the last stance planned);
    ``stance``: the plan of the current stance (or None in flight); ``preview``: the two
    upcoming stance plans.  The Raibert baseline (:class:`bid_wbc.baseline.RaibertPlanner`)
    plans no stance: its ``stance`` is None and its ``preview`` the two expected steps
    (:class:`bid_wbc.baseline.prediction.PredictedStep`).
    """

    phase: Phase
    stance_leg: int
    t_stance: float
    t_flight: float
    f_com_des: np.ndarray
    f_leg_des: np.ndarray
    foot_targets: np.ndarray
    target_legs: tuple[int, int]
    foot_refs: np.ndarray
    stance: StancePlan | None
    preview: tuple[StancePlan, StancePlan]
    foot_vel: np.ndarray
    foot_acc: np.ndarray
    stance_legs: tuple[int, ...]
    com_td_target: np.ndarray
