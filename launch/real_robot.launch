<!-- kiwi_controller_node on a real robot's CAN bus, and with urdf:= robot_state_publisher for
     the wheels' TF (docs/node.md).
     roslaunch kiwi_controller real_robot.launch [config:=ROBOT.yaml] [can_interface:=can0]
                                                 [node_config:=NODE.yaml] [urdf:=ROBOT.urdf]
                                                 [control_rate_hz:=100] [drive_profile:=kiwi]
     With urdf:= set, robot_description is loaded from it and gives the wheel layout, mass,
     inertia and CoG; values in `config` override it.
     Args:
       config         robot YAML (~robot, overrides node_config's), default config/ethon.yaml
       node_config    the node's parameters, default config/controller.yaml
       can_interface  SocketCAN interface (or a udp:// bus), default can0
       urdf           robot_description file, default "" (none: everything from the YAML)
       control_rate_hz  the control loop [Hz], default 100
       drive_profile  kiwi (the in-tree amplifiers' default PDOs) or cia402 (any CiA 402 drive with
                      csv: standard objects mapped by SDO; set drive_velocity_unit_rad_s in
                      node_config for its velocity unit), default kiwi (docs/can_protocol.md)
       use_imu        false: the node ignores imu/data (encoder-only limits, no slip detection);
                      default true (the robot's IMU driver publishes imu/data, its tf the mount) -->
<launch>
  <arg name="config" default="$(find kiwi_controller)/config/ethon.yaml"/>
  <arg name="node_config" default="$(find kiwi_controller)/config/controller.yaml"/>
  <arg name="can_interface" default="can0"/>
  <arg name="urdf" default=""/>
  <arg name="control_rate_hz" default="100.0"/>
  <arg name="drive_profile" default="kiwi"/>
  <arg name="use_imu" default="true"/>

  <param if="$(eval urdf != '')" name="robot_description" textfile="$(arg urdf)"/>

  <node pkg="kiwi_controller" type="kiwi_controller_node" name="kiwi_controller" output="screen" required="true">
    <rosparam command="load" file="$(arg node_config)"/>
    <rosparam command="load" file="$(arg config)"/>  <!-- ~robot, overrides node_config's -->
    <param name="can_interface" value="$(arg can_interface)"/>
    <param name="control_rate_hz" value="$(arg control_rate_hz)"/>
    <param name="drive_profile" value="$(arg drive_profile)"/>
    <param name="use_imu" value="$(arg use_imu)"/>
  </node>
  <!-- With a URDF: the wheels' frames from the node's joint_states (Debian: ros-robot-state-publisher). -->
  <node if="$(eval urdf != '')" pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>
</launch>
