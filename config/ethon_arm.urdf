<?xml version="1.0"?>
<!-- Ethon (config/ethon.urdf: base_link, wheels, conventions unchanged) with a 2-DoF arm of
     8 kg for the mass-properties tests (docs/mass_properties.md): base_link's <inertial> is the
     base alone (37 kg); the arm's links carry their own, so the whole robot's mass, CoG and I_z
     follow the joints (45 kg in all).
     - shoulder_yaw_joint: revolute about z at (0.1, 0, 0.6) (the body's top, 0.1 m forward).
     - upper_arm: 4 kg, a 0.3 x 0.08 x 0.08 m box along the link's x, CoM at (0.15, 0, 0).
     - elbow_joint: revolute about y at (0.3, 0, 0) in upper_arm; -90 deg points the forearm up.
     - forearm: 4 kg (the gripper included), a 0.3 x 0.06 x 0.06 m box, CoM at (0.15, 0, 0).
     Reach from the shoulder axis: 0.6 m. Box inertias m (b^2 + c^2) / 12 about each axis.
     test/urdf_model/test_urdf_tree.cpp checks two configurations by hand. -->
<robot name="ethon_arm">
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

  <!-- The arm. -->
  <joint name="shoulder_yaw_joint" type="revolute">
    <parent link="base_link"/>
    <child link="upper_arm"/>
    <origin xyz="0.1 0 0.6" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265358979" upper="3.14159265358979" effort="20" velocity="1.0"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <!-- 4 (0.08^2 + 0.08^2) / 12, 4 (0.3^2 + 0.08^2) / 12 twice -->
      <inertia ixx="0.00426666666666667" ixy="0" ixz="0" iyy="0.0321333333333333" iyz="0" izz="0.0321333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.08 0.08"/></geometry>
      <material name="arm_orange"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267949" upper="1.5707963267949" effort="10" velocity="1.0"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <!-- 4 (0.06^2 + 0.06^2) / 12, 4 (0.3^2 + 0.06^2) / 12 twice -->
      <inertia ixx="0.0024" ixy="0" ixz="0" iyy="0.0312" iyz="0" izz="0.0312"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.06 0.06"/></geometry>
      <material name="arm_orange"><color rgba="0.9 0.5 0.1 1"/></material>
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
