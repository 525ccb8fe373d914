<?xml version="1.0"?>
<!-- The Ethon robot (thesis §5.5.3) for kiwi_controller_node (docs/node.md "URDF").
     Conventions the node reads (src/node/controller_urdf.cpp):
     - base_link: REP-103 (x forward, y left, z up), origin at the geometric centre ON THE
       FLOOR. Its <inertial> is the whole robot as one rigid body: mass 37 kg, I_z 20 kg m^2
       about the vertical through the CoG, CoG at the inertial origin (-0.02, 0.02, 0.35) m.
       ixx = iyy = 12 (chosen, not the thesis's): a physical tensor needs ixx + iyy >= izz
       (src/urdf_model, docs/mass_properties.md).
       The wheel links carry no inertial: their mass is part of base_link's.
     - wheel_i_joint: continuous, parent base_link, origin AT THE WHEEL'S CONTACT POINT
       (z = 0); axis = the wheel's spin axis; the drive direction e_i (where a positive
       joint velocity pushes the robot) is axis x z.
     - the wheel radius is the wheel link's cylinder radius (0.05 m).
     Matches config/ethon.yaml; test/node/test_params.cpp checks that both give the same
     robot. -->
<robot name="ethon">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.02 0.02 0.35" rpy="0 0 0"/>
      <mass value="37.0"/>
      <inertia ixx="12.0" ixy="0" ixz="0" iyy="12.0" iyz="0" izz="20.0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.35" rpy="0 0 0"/>
      <geometry><cylinder radius="0.33" length="0.5"/></geometry>
      <material name="body_blue"><color rgba="0.2 0.35 0.7 1"/></material>
    </visual>
  </link>

  <!-- Wheel 1: contact point at 90 deg on r = 0.30 m; axis radial, outward;
       drive direction axis x z = (1.0000, -0.0000) (the clockwise tangent, thesis Fig. 16). -->
  <joint name="wheel_1_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_1"/>
    <origin xyz="1.83697019872103e-17 0.3 0" rpy="0 0 0"/>
    <axis xyz="6.12323399573677e-17 1 0"/>
  </joint>
  <link name="wheel_1">
    <!-- The link frame is at the contact point; the wheel centre is one radius above it. -->
    <visual>
      <origin xyz="0 0 0.05" rpy="1.5707963267949 0 3.14159265358979"/>
      <geometry><cylinder radius="0.05" length="0.04"/></geometry>
      <material name="wheel_grey"><color rgba="0.25 0.25 0.25 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="1.5707963267949 0 3.14159265358979"/>
      <geometry><cylinder radius="0.05" length="0.04"/></geometry>
    </collision>
  </link>
  <!-- Wheel 2: contact point at 210 deg on r = 0.30 m; axis radial, outward;
       drive direction axis x z = (-0.5000, 0.8660) (the clockwise tangent, thesis Fig. 16). -->
  <joint name="wheel_2_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_2"/>
    <origin xyz="-0.259807621135332 -0.15 0" rpy="0 0 0"/>
    <axis xyz="-0.866025403784439 -0.5 0"/>
  </joint>
  <link name="wheel_2">
    <!-- The link frame is at the contact point; the wheel centre is one radius above it. -->
    <visual>
      <origin xyz="0 0 0.05" rpy="1.5707963267949 0 5.23598775598299"/>
      <geometry><cylinder radius="0.05" length="0.04"/></geometry>
      <material name="wheel_grey"><color rgba="0.25 0.25 0.25 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="1.5707963267949 0 5.23598775598299"/>
      <geometry><cylinder radius="0.05" length="0.04"/></geometry>
    </collision>
  </link>
  <!-- Wheel 3: contact point at 330 deg on r = 0.30 m; axis radial, outward;
       drive direction axis x z = (-0.5000, -0.8660) (the clockwise tangent, thesis Fig. 16). -->
  <joint name="wheel_3_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_3"/>
    <origin xyz="0.259807621135332 -0.15 0" rpy="0 0 0"/>
    <axis xyz="0.866025403784438 -0.5 0"/>
  </joint>
  <link name="wheel_3">
    <!-- The link frame is at the contact point; the wheel centre is one radius above it. -->
    <visual>
      <origin xyz="0 0 0.05" rpy="1.5707963267949 0 7.33038285837618"/>
      <geometry><cylinder radius="0.05" length="0.04"/></geometry>
      <material name="wheel_grey"><color rgba="0.25 0.25 0.25 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="1.5707963267949 0 7.33038285837618"/>
      <geometry><cylinder radius="0.05" length="0.04"/></geometry>
    </collision>
  </link>
</robot>
