<!-- A simulated robot driven by the controller: the simulator (simulator.launch) and
     kiwi_controller_node on the userspace CAN bus, robot_state_publisher (Debian:
     ros-robot-state-publisher) for the wheels' TF, and with rviz:=true rviz on config/kiwi.rviz
     (robot, odom, ground truth, phase spaces). docs/node.md.
     roslaunch kiwi_controller simulated_robot.launch [config:=ROBOT.yaml] [sim_config:=SIM.yaml] [can_interface:=udp://239.255.0.1:30000]
                                                      [rviz:=false] [control_rate_hz:=100]
                                                      [publish_clock:=false] [real_time_factor:=1.0] [force_limits:=true]
                                                      [drive_profile:=kiwi] [can_fd:=false]
     robot_description comes from `urdf`, so the node takes the wheel layout, wheel radius,
     mass, inertia and CoG from the URDF and the rest from node_config's `robot:` section; the
     simulator uses `config` (the same robot).
     Args:
       config            the simulator's robot YAML, default config/ethon.yaml
       sim_config        the simulator's parameters (~sim: friction regions, IMU, ...),
                         default config/sim.yaml (simulator.launch's sim_config)
       node_config       the node's parameters, default config/controller.yaml
       urdf              robot_description, default config/ethon.urdf
       can_interface     the bus both use, default udp://239.255.0.1:30000; append ?bitrate=N to
                         give it a bitrate (frames take their wire time, arbitration by id)
       can_fd            true: the node's and the simulator's frames as CAN FD frames with bit-rate
                         switch, the node's bus-load check with FD frames (append
                         &dbitrate=D to a ?bitrate=N for the data phase); default false
       control_rate_hz   the node's control loop [Hz], default 100
       rviz              true: also rviz on config/kiwi.rviz; default false
       publish_clock     true: simulated time (/clock from kiwi_sim); default false
       real_time_factor  with publish_clock: simulated s per wall s; default 1.0
       force_limits      false: the node sends rim speeds only, no force budget (docs/node.md,
                         Force limits), for comparison; default true
       drive_profile     the PDO layout (docs/can_protocol.md, Drive profiles): kiwi, the in-tree
                         amplifier's default mapping, or cia402, the standard objects mapped by
                         SDO at start-up; default kiwi
       use_imu           false: the node ignores imu/data (encoder-only limits, no slip
                         detection) even with the simulator's IMU on; default true
       sim_mass_from_urdf  true: the simulator's true mass, CoG and I_z from `urdf` and its arm
                         (simulator.launch's mass_from_urdf); default false
       arm_config        the simulated arm's trajectory (simulator.launch); default none -->
<launch>
  <arg name="config" default="$(find kiwi_controller)/config/ethon.yaml"/>
  <arg name="sim_config" default="$(find kiwi_controller)/config/sim.yaml"/>
  <arg name="node_config" default="$(find kiwi_controller)/config/controller.yaml"/>
  <arg name="urdf" default="$(find kiwi_controller)/config/ethon.urdf"/>
  <arg name="can_interface" default="udp://239.255.0.1:30000"/>
  <arg name="can_fd" default="false"/>
  <arg name="control_rate_hz" default="100.0"/>
  <arg name="rviz" default="false"/>
  <arg name="publish_clock" default="false"/>   <!-- true: simulated time (/clock from kiwi_sim) -->
  <arg name="real_time_factor" default="1.0"/>
  <arg name="force_limits" default="true"/>
  <arg name="drive_profile" default="kiwi"/>
  <arg name="use_imu" default="true"/>
  <arg name="sim_mass_from_urdf" default="false"/>
  <arg name="arm_config" default=""/>

  <param name="robot_description" textfile="$(arg urdf)"/>

  <include file="$(find kiwi_controller)/launch/simulator.launch">
    <arg name="config" value="$(arg config)"/>
    <arg name="sim_config" value="$(arg sim_config)"/>
    <arg name="can_interface" value="$(arg can_interface)"/>
    <arg name="can_fd" value="$(arg can_fd)"/>
    <arg name="publish_clock" value="$(arg publish_clock)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="mass_from_urdf" value="$(arg sim_mass_from_urdf)"/>
    <arg name="arm_config" value="$(arg arm_config)"/>
  </include>

  <node pkg="kiwi_controller" type="kiwi_controller_node" name="kiwi_controller" output="screen" required="true">
    <rosparam command="load" file="$(arg node_config)"/>
    <param name="can_interface" value="$(arg can_interface)"/>
    <param name="can_fd" value="$(arg can_fd)"/>
    <param name="control_rate_hz" value="$(arg control_rate_hz)"/>
    <param name="force_limits" value="$(arg force_limits)"/>
    <param name="drive_profile" value="$(arg drive_profile)"/>
    <param name="use_imu" value="$(arg use_imu)"/>
  </node>

  <!-- The wheels' frames (base_link → wheel_i) from the node's joint_states (encoder angles). -->
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find kiwi_controller)/config/kiwi.rviz"/>
</launch>
