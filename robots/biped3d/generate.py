"""Write ``biped3d.urdf`` from the parameters below (inertias are computed, not typed).

Run from anywhere: ``python robots/biped3d/generate.py``.  The file it writes is committed; edit
the parameters here and re-run rather than editing the URDF by hand.

Geometry (all lengths [m], masses [kg]):

* ``torso`` is the root link (robot.toml adds the free-flyer joint).  Its origin is the pelvis
  centre; the hip yaw joints sit at y = +-HIP_Y, z = 0; the hip roll and pitch joints share one
  point HIP_DROP below (the "hip").  The torso carries the arms and head (visual only) and most of
  the mass, its CoM TORSO_COM_Z above the torso origin (0.15 m above the hip pitch joints), with
  an explicit rotational inertia of a heavy upper body with arms.
* Leg chain (from the torso): hip_yaw (z), hip_roll (x), hip_pitch (y), knee (y), ankle_pitch (y),
  ankle_roll (x).  A positive pitch rotation about +y swings a limb pointing down backwards:
  knee > 0 bends the knee (shank backwards), hip_pitch < 0 swings the thigh forwards.
* The foot is a box FOOT_X x FOOT_Y x FOOT_Z under the ankle (centre FOOT_DX ahead of it, sole
  ANKLE_H below the ankle joint) with four 5 mm collision spheres at the sole corners, bottoms on
  the sole plane, and a massless fixed frame ``<side>_sole`` at the sole centre (the foot frame).
"""
from __future__ import annotations

from pathlib import Path

TOTAL_MASS = 50.0
HIP_Y = 0.10
HIP_DROP = 0.03
THIGH = 0.52
SHANK = 0.52
ANKLE_H = 0.07
FOOT_X, FOOT_Y, FOOT_Z = 0.20, 0.08, 0.03
FOOT_DX = 0.01
SPHERE_R = 0.005
TORSO_COM_Z = 0.12
TORSO_INERTIA = (3.6, 3.3, 2.2)  # ixx, iyy, izz about the torso CoM [kg m^2]

M_HIP_YAW, M_HIP_ROLL, M_THIGH, M_SHANK, M_ANKLE, M_FOOT = 0.5, 0.5, 2.5, 1.5, 0.2, 0.5
R_THIGH, R_SHANK = 0.05, 0.04

# name, axis, lower, upper, effort [N m]
JOINTS = {
    "hip_yaw": ("0 0 1", -0.6, 0.6, 100.0),
    "hip_roll": ("1 0 0", -0.5, 0.5, 300.0),
    "hip_pitch": ("0 1 0", -1.8, 1.0, 400.0),
    "knee": ("0 1 0", 0.0, 2.4, 600.0),
    "ankle_pitch": ("0 1 0", -1.0, 1.0, 300.0),
    "ankle_roll": ("1 0 0", -0.5, 0.5, 100.0),
}
VELOCITY = 30.0


def cylinder(m: float, r: float, h: float) -> tuple[float, float, float]:
    """Inertia of a solid cylinder along z about its centre."""
    ixx = m * (3 * r * r + h * h) / 12
    return ixx, ixx, m * r * r / 2


def box(m: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Inertia of a solid box about its centre."""
    return m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12


def sphere(m: float, r: float) -> tuple[float, float, float]:
    i = 2 * m * r * r / 5
    return i, i, i


def f(x: float) -> str:
    return f"{x:.10g}"


def inertial(m: float, xyz: tuple[float, float, float], inertia: tuple[float, float, float]) -> str:
    ixx, iyy, izz = inertia
    return (f'    <inertial>\n      <origin xyz="{f(xyz[0])} {f(xyz[1])} {f(xyz[2])}" rpy="0 0 0"/>\n'
            f'      <mass value="{f(m)}"/>\n'
            f'      <inertia ixx="{f(ixx)}" ixy="0" ixz="0" iyy="{f(iyy)}" iyz="0" izz="{f(izz)}"/>\n'
            f'    </inertial>\n')


def visual(geometry: str, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), material="grey") -> str:
    return (f'    <visual>\n      <origin xyz="{f(xyz[0])} {f(xyz[1])} {f(xyz[2])}" '
            f'rpy="{f(rpy[0])} {f(rpy[1])} {f(rpy[2])}"/>\n'
            f'      <geometry>{geometry}</geometry>\n      <material name="{material}"/>\n'
            f'    </visual>\n')


def joint(name: str, parent: str, child: str, xyz=(0.0, 0.0, 0.0), kind: str | None = None) -> str:
    text = f'  <joint name="{name}" type="{"fixed" if kind == "fixed" else "revolute"}">\n'
    text += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    text += f'    <origin xyz="{f(xyz[0])} {f(xyz[1])} {f(xyz[2])}" rpy="0 0 0"/>\n'
    if kind != "fixed":
        axis, lower, upper, effort = JOINTS[kind]
        text += (f'    <axis xyz="{axis}"/>\n    <limit lower="{f(lower)}" upper="{f(upper)}" '
                 f'effort="{f(effort)}" velocity="{f(VELOCITY)}"/>\n')
    return text + "  </joint>\n"


def leg(side: str, sign: float) -> str:
    s = side
    colour = "blue" if side == "left" else "red"
    text = f"  <!-- {side} leg -->\n"
    # hip yaw link: a short cylinder between the pelvis and the hip
    text += f'  <link name="{s}_hip_yaw_link">\n'
    text += inertial(M_HIP_YAW, (0, 0, -HIP_DROP / 2), cylinder(M_HIP_YAW, 0.04, HIP_DROP))
    text += visual(f'<cylinder radius="0.04" length="{f(HIP_DROP)}"/>', (0, 0, -HIP_DROP / 2),
                   material="dark")
    text += "  </link>\n"
    text += joint(f"{s}_hip_yaw", "torso", f"{s}_hip_yaw_link", (0, sign * HIP_Y, 0), "hip_yaw")
    # hip roll link: a small box at the hip point
    text += f'  <link name="{s}_hip_roll_link">\n'
    text += inertial(M_HIP_ROLL, (0, 0, 0), box(M_HIP_ROLL, 0.08, 0.06, 0.06))
    text += visual('<box size="0.08 0.06 0.06"/>', material="dark")
    text += "  </link>\n"
    text += joint(f"{s}_hip_roll", f"{s}_hip_yaw_link", f"{s}_hip_roll_link", (0, 0, -HIP_DROP),
                  "hip_roll")
    # thigh: a cylinder from the hip to the knee
    text += f'  <link name="{s}_thigh">\n'
    text += inertial(M_THIGH, (0, 0, -THIGH / 2), cylinder(M_THIGH, R_THIGH, THIGH))
    text += visual(f'<cylinder radius="{f(R_THIGH)}" length="{f(THIGH)}"/>', (0, 0, -THIGH / 2),
                   material=colour)
    text += "  </link>\n"
    text += joint(f"{s}_hip_pitch", f"{s}_hip_roll_link", f"{s}_thigh", (0, 0, 0), "hip_pitch")
    # shank: a cylinder from the knee to the ankle
    text += f'  <link name="{s}_shank">\n'
    text += inertial(M_SHANK, (0, 0, -SHANK / 2), cylinder(M_SHANK, R_SHANK, SHANK))
    text += visual(f'<cylinder radius="{f(R_SHANK)}" length="{f(SHANK)}"/>', (0, 0, -SHANK / 2),
                   material=colour)
    text += visual('<sphere radius="0.05"/>', material="dark")  # knee cap
    text += "  </link>\n"
    text += joint(f"{s}_knee", f"{s}_thigh", f"{s}_shank", (0, 0, -THIGH), "knee")
    # ankle pitch link: a small sphere at the ankle
    text += f'  <link name="{s}_ankle_pitch_link">\n'
    text += inertial(M_ANKLE, (0, 0, 0), sphere(M_ANKLE, 0.03))
    text += visual('<sphere radius="0.03"/>', material="dark")
    text += "  </link>\n"
    text += joint(f"{s}_ankle_pitch", f"{s}_shank", f"{s}_ankle_pitch_link", (0, 0, -SHANK),
                  "ankle_pitch")
    # foot: a box under the ankle, four collision spheres at the sole corners
    zc = -ANKLE_H + FOOT_Z / 2
    text += f'  <link name="{s}_foot">\n'
    text += inertial(M_FOOT, (FOOT_DX, 0, zc), box(M_FOOT, FOOT_X, FOOT_Y, FOOT_Z))
    text += visual(f'<box size="{f(FOOT_X)} {f(FOOT_Y)} {f(FOOT_Z)}"/>', (FOOT_DX, 0, zc),
                   material=colour)
    strut = ANKLE_H - FOOT_Z
    text += visual(f'<cylinder radius="0.015" length="{f(strut)}"/>', (0, 0, -strut / 2),
                   material="dark")
    for dx in (FOOT_X / 2, -FOOT_X / 2):
        for dy in (FOOT_Y / 2, -FOOT_Y / 2):
            text += (f'    <collision>\n      <origin xyz="{f(FOOT_DX + dx)} {f(dy)} '
                     f'{f(-ANKLE_H + SPHERE_R)}" rpy="0 0 0"/>\n'
                     f'      <geometry><sphere radius="{f(SPHERE_R)}"/></geometry>\n'
                     f'    </collision>\n')
    text += "  </link>\n"
    text += joint(f"{s}_ankle_roll", f"{s}_ankle_pitch_link", f"{s}_foot", (0, 0, 0), "ankle_roll")
    # sole frame: massless, no geometry, at the sole centre on the sole plane
    text += f'  <link name="{s}_sole"/>\n'
    text += joint(f"{s}_sole_joint", f"{s}_foot", f"{s}_sole", (FOOT_DX, 0, -ANKLE_H), "fixed")
    return text


def urdf() -> str:
    leg_mass = M_HIP_YAW + M_HIP_ROLL + M_THIGH + M_SHANK + M_ANKLE + M_FOOT
    torso_mass = TOTAL_MASS - 2 * leg_mass
    text = ('<?xml version="1.0"?>\n<!-- Generated by generate.py: edit the parameters there and '
            're-run; do not edit by hand. -->\n<robot name="biped3d">\n')
    text += ('  <mujoco>\n    <compiler fusestatic="false" discardvisual="false"/>\n'
             '  </mujoco>\n')
    for name, rgba in (("grey", "0.7 0.7 0.72 1"), ("dark", "0.25 0.25 0.28 1"),
                       ("blue", "0.25 0.45 0.85 1"), ("red", "0.85 0.3 0.25 1"),
                       ("skin", "0.9 0.75 0.6 1")):
        text += f'  <material name="{name}"><color rgba="{rgba}"/></material>\n'
    text += '  <link name="torso">\n'
    text += f"    <!-- {f(torso_mass)} kg upper body with arms and head; explicit inertia -->\n"
    text += inertial(torso_mass, (0, 0, TORSO_COM_Z), TORSO_INERTIA)
    text += visual('<box size="0.16 0.30 0.08"/>', (0, 0, 0.0))  # pelvis
    text += visual('<box size="0.20 0.36 0.40"/>', (0, 0, 0.28))  # chest
    text += visual('<sphere radius="0.10"/>', (0, 0, 0.60), material="skin")  # head
    for side, sign in (("left", 1.0), ("right", -1.0)):
        text += visual('<cylinder radius="0.035" length="0.55"/>', (0, sign * 0.22, 0.22),
                       material="dark")  # arm
    text += "  </link>\n"
    text += leg("left", 1.0) + leg("right", -1.0)
    return text + "</robot>\n"


if __name__ == "__main__":
    out = Path(__file__).resolve().parent / "biped3d.urdf"
    out.write_text(urdf())
    print(f"wrote {out}")
