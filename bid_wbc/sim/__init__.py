"""Simulators closing the loop: the paper's point mass (exact integration), a MuJoCo plant for
multibody robots, and schedules of external forces.  The Drake plant for the same robots
(:mod:`bid_wbc.sim.drake_plant`, :mod:`bid_wbc.sim.drake_model`) needs the drake extra and is
imported from its module, not here."""
from .mujoco_model import StateMap, build_mujoco_model
from .mujoco_plant import MujocoPlant
from .perturbations import ForceSchedule, ForceWindow
from .plant import Measurement, Plant
from .point_mass import PointMassBiped

__all__ = ["ForceSchedule", "ForceWindow", "Measurement", "MujocoPlant", "Plant",
           "PointMassBiped", "StateMap", "build_mujoco_model"]
