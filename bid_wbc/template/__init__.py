"""The BID template (paper Sec. III): CoM polynomials, flight prediction, force focusing,
steering, phase machine, swing splines and the planner facade."""
from .flight import FlightPrediction, predict_touchdown, time_to_apex, time_to_touchdown, touchdown_height
from .horizontal import CmpNodes, HorizontalPlan, cmp_trajectory, plan_horizontal
from .phase import Phase, PhaseMachine, other_leg
from .path import planned_path
from .planner import BidPlanner, TemplateOutput
from .stance import StancePlan, plan_stance
from .steering import LEFT, RIGHT, Joystick, sway_sign
from .swing import swing_position, swing_state
from .vertical import VerticalPlan, plan_vertical

__all__ = [
    "BidPlanner", "CmpNodes", "FlightPrediction", "HorizontalPlan", "Joystick", "LEFT", "Phase",
    "PhaseMachine", "RIGHT", "StancePlan", "TemplateOutput", "VerticalPlan", "cmp_trajectory",
    "other_leg", "plan_horizontal", "plan_stance", "plan_vertical", "planned_path",
    "predict_touchdown", "swing_position", "swing_state", "sway_sign", "time_to_apex", "time_to_touchdown",
    "touchdown_height",
]
