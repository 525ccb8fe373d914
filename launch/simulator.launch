<!-- The simulator alone: kiwi_sim, the simulated robot with its three firmware amplifiers on
     the CAN bus, waiting for a master (docs/simulator.md). simulated_robot.launch adds the
     controller node.
     roslaunch kiwi_controller simulator.launch [config:=ROBOT.yaml] [sim_config:=SIM.yaml] [can_interface:=udp://239.255.0.1:30000|vcan0]
                                                [can_fd:=false]
                                                [publish_clock:=true] [real_time_factor:=1.0]
     Args:
       config            robot YAML (~robot), default config/ethon.yaml
       sim_config        simulator YAML (~sim: its `sim:` section), default config/sim.yaml
       can_interface     the bus: udp://239.X.Y.Z:PORT[?bitrate=N] (userspace) or a SocketCAN name; default udp://239.255.0.1:30000
       can_fd            true: the amplifiers' frames as CAN FD frames with bit-rate switch (a bus
                         that carries FD: udp://...?bitrate=N&dbitrate=D, or an FD SocketCAN
                         interface; docs/can_transport.md, FD framing); default false
       publish_clock     true: simulated time on /clock and /use_sim_time set; default false (wall clock)
       real_time_factor  with publish_clock: simulated s per wall s, <= 0 as fast as possible; default 1.0
       mass_from_urdf    true: the plant's mass, CoG and I_z from robot_description's links and
                         arm joints (set robot_description first); default false (the YAML's)
       arm_config        a YAML with `arm_trajectory:` (e.g. config/ethon_arm_trajectory.yaml),
                         loaded as ~arm_trajectory; needs mass_from_urdf; default none -->
<launch>
  <arg name="config" default="$(find kiwi_controller)/config/ethon.yaml"/>
  <arg name="sim_config" default="$(find kiwi_controller)/config/sim.yaml"/>
  <arg name="can_interface" default="udp://239.255.0.1:30000"/>
  <arg name="can_fd" default="false"/>
  <arg name="publish_clock" default="false"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="mass_from_urdf" default="false"/>
  <arg name="arm_config" default=""/>

  <!-- Other nodes follow the simulated clock when the simulator publishes it. -->
  <param name="/use_sim_time" value="$(arg publish_clock)"/>

  <node pkg="kiwi_controller" type="kiwi_sim" name="kiwi_sim" output="screen" required="true">
    <rosparam command="load" file="$(arg config)"/>      <!-- ~robot -->
    <rosparam command="load" file="$(arg sim_config)"/>  <!-- ~sim -->
    <param name="can_interface" value="$(arg can_interface)"/>
    <param name="can_fd" value="$(arg can_fd)"/>
    <param name="publish_clock" value="$(arg publish_clock)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="mass_from_urdf" value="$(arg mass_from_urdf)"/>
    <rosparam if="$(eval arg('arm_config') != '')" command="load" file="$(arg arm_config)"/>  <!-- ~arm_trajectory -->
  </node>
</launch>
