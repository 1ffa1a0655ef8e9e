<?xml version="1.0"?>
<!-- The imavm Mecanum robot. imavm_sim reads: base_link mass and izz (M of Eq. (5)), the base
     collision box (footprint), the four wheel joints' positions (l_x, l_y of Eq. (4)), the wheel
     collision cylinder radius (r), and the wheel joint limits (torque [N m], speed [rad/s]).
     Wheel order: front-left, front-right, rear-left, rear-right (Eq. (4)).
     The laser_* links are where a scenario's sensors.lidars[].link can mount a LiDAR (any link
     fixed to base_link can): laser_front on the top plate at the front edge (the front270 layout),
     laser_fl and laser_rr at bumper height on opposite corners, facing out (the two270 layout). -->
<robot name="imavm_mecanum">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.15" ixy="0" ixz="0" iyy="0.25" iyz="0" izz="0.35"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><box size="0.50 0.40 0.20"/></geometry>
    </collision>
  </link>
  <link name="wheel_fl"><collision><geometry><cylinder radius="0.05" length="0.04"/></geometry></collision></link>
  <link name="wheel_fr"><collision><geometry><cylinder radius="0.05" length="0.04"/></geometry></collision></link>
  <link name="wheel_rl"><collision><geometry><cylinder radius="0.05" length="0.04"/></geometry></collision></link>
  <link name="wheel_rr"><collision><geometry><cylinder radius="0.05" length="0.04"/></geometry></collision></link>
  <joint name="wheel_fl_joint" type="continuous">
    <parent link="base_link"/><child link="wheel_fl"/>
    <origin xyz="0.20 0.17 -0.05" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit effort="3.0" velocity="30.0"/>
  </joint>
  <joint name="wheel_fr_joint" type="continuous">
    <parent link="base_link"/><child link="wheel_fr"/>
    <origin xyz="0.20 -0.17 -0.05" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit effort="3.0" velocity="30.0"/>
  </joint>
  <joint name="wheel_rl_joint" type="continuous">
    <parent link="base_link"/><child link="wheel_rl"/>
    <origin xyz="-0.20 0.17 -0.05" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit effort="3.0" velocity="30.0"/>
  </joint>
  <joint name="wheel_rr_joint" type="continuous">
    <parent link="base_link"/><child link="wheel_rr"/>
    <origin xyz="-0.20 -0.17 -0.05" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit effort="3.0" velocity="30.0"/>
  </joint>
  <link name="laser_front"/>
  <link name="laser_fl"/>
  <link name="laser_rr"/>
  <joint name="laser_front_joint" type="fixed">
    <parent link="base_link"/><child link="laser_front"/>
    <origin xyz="0.25 0 0.15" rpy="0 0 0"/>
  </joint>
  <joint name="laser_fl_joint" type="fixed">
    <parent link="base_link"/><child link="laser_fl"/>
    <origin xyz="0.25 0.20 0" rpy="0 0 0.785398163397448"/>
  </joint>
  <joint name="laser_rr_joint" type="fixed">
    <parent link="base_link"/><child link="laser_rr"/>
    <origin xyz="-0.25 -0.20 0" rpy="0 0 -2.35619449019234"/>
  </joint>
</robot>
