"""Colours, sizes and the default camera of the running view (one place to restyle it)."""
from __future__ import annotations

from dataclasses import dataclass


def rgb(color: int) -> tuple[int, int, int]:
    """0xRRGGBB -> (r, g, b) in 0..255."""
    return (color >> 16) & 0xFF, (color >> 8) & 0xFF, color & 0xFF


@dataclass(frozen=True)
class Style:
    """Look of the scene: colours (0xRRGGBB) and sizes [m]."""

    ground: int = 0xDCC9A0          # sand; drawn unlit, so its pixels are exactly this colour
    terrain: int = 0x8D99AE         # steps, stones and boxes of a terrain (slate)
    terrain_width: float = 2.0      # width across the path of a step of a steps terrain [m]
    ground_grid: int = 0xB09A6C
    com: int = 0xD7263D             # crimson CoM body
    foot: int = 0x2B2D42
    leg: int = 0x8D99AE             # swing leg
    leg_stance: int = 0xF9C80E      # stance leg highlight (yellow)
    force: int = 0x2E9E44           # leg force arrow (green)
    target_next: int = 0xE84393     # next foot target (magenta)
    target_second: int = 0x9B7BEA   # second foot target (lavender)
    plan: int = 0x00B4D8            # planned CoM path (cyan)
    joystick_path: int = 0xFFFFFF   # nominal path ribbon (white)
    joystick_heading: int = 0x222222
    foot_force: int = 0xF77F00      # per-foot ground force arrows of multibody robots (orange)
    td_target: int = 0x1D4ED8       # planned CoM at the next touch-down (blue)

    com_radius: float = 0.10
    com_radius_multibody: float = 0.04   # the CoM marker inside a URDF robot
    td_target_radius: float = 0.035
    foot_radius: float = 0.035
    leg_radius: float = 0.015
    force_shaft_radius: float = 0.02
    force_head_radius: float = 0.05
    force_head_length: float = 0.12
    target_radius: float = 0.07
    target_thickness: float = 0.006
    plan_radius: float = 0.01
    plan_points: int = 24           # at most this many points of com_plan are drawn
    path_width: float = 0.03
    heading_length: float = 0.25
    heading_radius: float = 0.06
    grid_spacing: float = 1.0
    ground_margin: float = 20.0     # ground extends this far beyond the run [m]
    live_ground_half_extent: float = 60.0


#: Camera position [m] relative to the followed point (the CoM's xy at ``look_height``), meshcat
#: world coordinates.  Seen from the right side, a little ahead and above; the robot runs left to
#: right on screen.  three.js' orbit controls always look at the origin of the view.
DEFAULT_CAMERA = (1.4, -2.6, 0.6)
#: Height [m] above the floor of the followed point (the view centre).
DEFAULT_LOOK_HEIGHT = 0.9
#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV_DEG = 75.0
