"""Simulators closing the loop: the paper's point mass (exact integration) and schedules of
external forces."""
from .perturbations import ForceSchedule, ForceWindow
from .point_mass import PointMassBiped

__all__ = ["ForceSchedule", "ForceWindow", "PointMassBiped"]
