<?xml version="1.0"?>
<!--
  The robot of the paper's simulations (Sec. IV): a 50 kg point mass with two massless legs
  ending in point feet.

  * `base` carries the whole mass; its origin is the centre of mass (CoM).  robot.toml loads it
    with a translation-only root joint (pin.JointModelTranslation), so q = CoM position [m],
    v = CoM velocity [m/s] and the mass matrix is M = 50 kg * I3 (regular, so its dynamics never return NaN).
    The rotational inertia (a solid sphere of radius 0.1 m) does not enter M with that root;
    it is there so that the file also loads regularly with a free-flyer root.
  * The feet are NOT degrees of freedom.  For the "massless_leg_point_foot" contact model the
    stance foot is the world point where it touched down and the leg transmits a force from the
    foot to `base` along the leg.  `left_foot` / `right_foot` are massless frames fixed to `base`
    (nominal leg length 1 m, hip width 0.2 m), used for naming and visualisation only.
-->
<robot name="point_mass_biped">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="50.0"/>
      <inertia ixx="0.2" ixy="0.0" ixz="0.0" iyy="0.2" iyz="0.0" izz="0.2"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </visual>
  </link>
  <link name="left_foot"/>
  <link name="right_foot"/>
  <joint name="left_foot_fixed" type="fixed">
    <parent link="base"/>
    <child link="left_foot"/>
    <origin xyz="0 0.1 -1.0" rpy="0 0 0"/>
  </joint>
  <joint name="right_foot_fixed" type="fixed">
    <parent link="base"/>
    <child link="right_foot"/>
    <origin xyz="0 -0.1 -1.0" rpy="0 0 0"/>
  </joint>
</robot>
