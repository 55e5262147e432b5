"""Baseline controllers on the same plant and loop as BID: Raibert's hopping controller
(:class:`RaibertPlanner`, parameters :class:`RaibertParams`; on a multibody robot with sensed
feet :class:`bid_wbc.baseline.multibody.RaibertMultibodyPlanner`; see docs/raibert.md)."""
from .params import RaibertParams, raibert_from_table
from .planner import RaibertPlanner

__all__ = ["RaibertParams", "RaibertPlanner", "raibert_from_table"]
