<!-- The simulated mobile manipulator: simulated_robot.launch with robot_description =
     config/ethon_arm.urdf (Ethon with an 8 kg 2-DoF arm, 45 kg), the simulator's true mass
     distribution from that URDF, and its arm following config/ethon_arm_trajectory.yaml.
     kiwi_sim publishes the arm's joints on joint_states (the node publishes the wheels' there;
     robot_state_publisher merges them by name); sim/payload (geometry_msgs/InertiaStamped)
     adds a payload to the simulated robot (docs/simulator.md, "Arm and payloads").
     roslaunch kiwi_controller mobile_manipulator.launch [arm_config:=TRAJECTORY.yaml] [rviz:=false]
                                                         [publish_clock:=false] [real_time_factor:=1.0]
                                                         [can_interface:=udp://239.255.0.1:30000]
     Args:
       urdf              robot_description, default config/ethon_arm.urdf
       arm_config        the arm's trajectory (~arm_trajectory), default config/ethon_arm_trajectory.yaml
       others            as simulated_robot.launch -->
<launch>
  <arg name="urdf" default="$(find kiwi_controller)/config/ethon_arm.urdf"/>
  <arg name="arm_config" default="$(find kiwi_controller)/config/ethon_arm_trajectory.yaml"/>
  <arg name="config" default="$(find kiwi_controller)/config/ethon.yaml"/>
  <arg name="node_config" default="$(find kiwi_controller)/config/controller.yaml"/>
  <arg name="can_interface" default="udp://239.255.0.1:30000"/>
  <arg name="control_rate_hz" default="100.0"/>
  <arg name="rviz" default="false"/>
  <arg name="publish_clock" default="false"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="force_limits" default="true"/>

  <include file="$(find kiwi_controller)/launch/simulated_robot.launch">
    <arg name="urdf" value="$(arg urdf)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="node_config" value="$(arg node_config)"/>
    <arg name="can_interface" value="$(arg can_interface)"/>
    <arg name="control_rate_hz" value="$(arg control_rate_hz)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="publish_clock" value="$(arg publish_clock)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="force_limits" value="$(arg force_limits)"/>
    <arg name="sim_mass_from_urdf" value="true"/>
    <arg name="arm_config" value="$(arg arm_config)"/>
  </include>
</launch>
