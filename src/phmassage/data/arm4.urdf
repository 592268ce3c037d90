<?xml version="1.0"?>
<!--
  phmassage 4-DOF anthropomorphic compliant massage arm (docs/physics.md §9.1).

  Joints: J1 shoulder yaw (z), J2 shoulder pitch (y), J3 upper-arm roll (x, along the upper arm),
  J4 elbow pitch (y).  At q = 0 the arm points along +x; gravity is -z.  SI units (m, kg, kg·m², rad).
  Links are solid cylinders for their inertias:  I_axis = m r²/2,  I_perp = m (3 r² + L²)/12.
  The rotor masses are lumped into the preceding links (Spong's assumption); the joint elasticity,
  rotor inertia and damping are not in this file: they are ArmParams.

  Frame "massage_head": the CENTRE of the spherical (ceramic hemisphere) head, radius 0.02 m,
  0.36 m from the elbow along the forearm axis; the contact point of the straight arm is 0.38 m
  from the elbow (centre + radius).  Its axes are those of the forearm.
-->
<robot name="phmassage_arm4">
  <!-- visual geometry (drawing only, ignored by the dynamics): the cylinders of the inertia model;
       the head housing ends at the sphere centre, the head sphere itself (ArmParams.head_radius)
       is drawn by the animation -->
  <material name="arm_light"><color rgba="0.78 0.80 0.84 1"/></material>
  <material name="arm_dark"><color rgba="0.35 0.38 0.44 1"/></material>
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.02"/></geometry>
      <material name="arm_dark"/>
    </visual>
  </link>

  <!-- J1 shoulder yaw about z, at the base origin -->
  <joint name="shoulder_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_yaw_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" effort="40.0" velocity="3.0"/>
  </joint>
  <!-- J1 body: 1.0 kg, cylinder r = 0.04 m, L = 0.08 m along z, COM halfway to J2 -->
  <link name="shoulder_yaw_link">
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="arm_dark"/>
    </visual>
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.000933333" ixy="0" ixz="0" iyy="0.000933333" iyz="0" izz="0.0008"/>
    </inertial>
  </link>

  <!-- J2 shoulder pitch about y, 0.08 m above J1 -->
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder_yaw_link"/>
    <child link="shoulder_pitch_link"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.92" upper="1.92" effort="40.0" velocity="3.0"/>
  </joint>
  <!-- J2 body: 0.5 kg, cylinder r = 0.04 m, L = 0.08 m along y, centred on the J2 axis -->
  <link name="shoulder_pitch_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="arm_dark"/>
    </visual>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000466667" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.000466667"/>
    </inertial>
  </link>

  <!-- J3 upper-arm roll about x (along the upper arm), at the shoulder -->
  <joint name="upper_arm_roll" type="revolute">
    <parent link="shoulder_pitch_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.967" upper="2.967" effort="20.0" velocity="3.0"/>
  </joint>
  <!-- upper arm: 2.5 kg, cylinder r = 0.04 m, L = 0.30 m along x, COM 0.15 m -->
  <link name="upper_arm_link">
    <visual>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.30"/></geometry>
      <material name="arm_light"/>
    </visual>
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.01975" iyz="0" izz="0.01975"/>
    </inertial>
  </link>

  <!-- J4 elbow pitch about y, 0.30 m along the upper arm -->
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" effort="20.0" velocity="3.0"/>
  </joint>
  <!-- forearm: 1.5 kg, cylinder r = 0.03 m, L = 0.28 m along x, COM 0.14 m from the elbow -->
  <link name="forearm_link">
    <visual>
      <origin xyz="0.14 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.28"/></geometry>
      <material name="arm_light"/>
    </visual>
    <inertial>
      <origin xyz="0.14 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.000675" ixy="0" ixz="0" iyy="0.0101375" iyz="0" izz="0.0101375"/>
    </inertial>
  </link>

  <!-- head body, rigid on the forearm: 0.5 kg, cylinder r = 0.03 m, L = 0.10 m, COM 0.33 m from the elbow -->
  <joint name="head_mount" type="fixed">
    <parent link="forearm_link"/>
    <child link="head_link"/>
    <origin xyz="0.28 0 0" rpy="0 0 0"/>
  </joint>
  <link name="head_link">
    <visual>
      <origin xyz="0.04 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.08"/></geometry>
      <material name="arm_dark"/>
    </visual>
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000225" ixy="0" ixz="0" iyy="0.000529167" iyz="0" izz="0.000529167"/>
    </inertial>
  </link>

  <!-- massage_head: centre of the hemispherical head (R = 0.02 m), 0.36 m from the elbow -->
  <joint name="massage_head_joint" type="fixed">
    <parent link="head_link"/>
    <child link="massage_head"/>
    <origin xyz="0.08 0 0" rpy="0 0 0"/>
  </joint>
  <link name="massage_head"/>
</robot>
