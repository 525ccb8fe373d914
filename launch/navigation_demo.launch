<!-- The navigation demo: the simulated robot (simulated_robot.launch), the world around it
     (kiwi_world_sim: laser, collisions), a local planner (dwa_planner.launch or
     nd_planner.launch) driving a goal sequence through the cluttered room, and
     kiwi_demo_summary (docs/planners.md).
     roslaunch kiwi_controller navigation_demo.launch [planner:=dwa|nd] [rviz:=false]
                                                      [world:=worlds/demo_room.yaml] [goals:=config/demo_goals.yaml]
                                                      [can_interface:=udp://239.255.0.1:30000]
                                                      [publish_clock:=false] [real_time_factor:=1.0] [timeout_s:=400]
                                                      [force_limits:=true]
     Frames: the world and the goals are in `map`; the simulator and the controller's
     odometry start at 0 in `odom`, which kiwi_world_sim places at the goal file's `start:`
     (static tf map → odom). Headless, kiwi_demo_summary prints progress and the final
     SUMMARY line, then exits, which ends the launch (required).
     Args:
       planner           dwa or nd, default dwa
       rviz              true: rviz on config/demo.rviz; default false
       config            robot YAML, default config/ethon.yaml
       can_interface     the bus, default udp://239.255.0.1:30000
       world             world YAML or map_server YAML, default worlds/demo_room.yaml (the demo room as a map)
       goals             goal file (start: and goals:), default config/demo_goals.yaml
       publish_clock     true: simulated time; default false
       real_time_factor  with publish_clock: simulated s per wall s; default 1.0
       timeout_s         ROS-time seconds after which the summary gives up (result timeout), default 400
       force_limits      false: the node without its force budget (the old behaviour); default true
       summary           false: no kiwi_demo_summary (the rostests check on their own); default true
      exit_after_summary  false: the summary stays after its SUMMARY line until the launch is stopped
                        (scripts/demo.sh then stops it with SIGINT, so a successful end prints no
                        "REQUIRED process … has died!"); default true -->
<launch>
  <arg name="planner" default="dwa"/>
  <arg name="rviz" default="false"/>
  <arg name="config" default="$(find kiwi_controller)/config/ethon.yaml"/>
  <arg name="can_interface" default="udp://239.255.0.1:30000"/>
  <arg name="world" default="$(find kiwi_controller)/worlds/demo_room.yaml"/>
  <arg name="goals" default="$(find kiwi_controller)/config/demo_goals.yaml"/>
  <arg name="publish_clock" default="false"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="timeout_s" default="400"/>
  <arg name="force_limits" default="true"/>
  <arg name="summary" default="true"/>
  <arg name="exit_after_summary" default="true"/>

  <include file="$(find kiwi_controller)/launch/simulated_robot.launch">
    <arg name="config" value="$(arg config)"/>
    <arg name="can_interface" value="$(arg can_interface)"/>
    <arg name="rviz" value="false"/>
    <arg name="publish_clock" value="$(arg publish_clock)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="force_limits" value="$(arg force_limits)"/>
  </include>

  <!-- The controller's phase-space panel beside the room, flat, for config/demo.rviz's top-down
       view (docs/node.md, "The phase spaces in rviz"). -->
  <group ns="kiwi_controller">
    <param name="phase_space_frame" value="map"/>
    <rosparam param="phase_space_origin_m">[10.6, 9.8, 0.0]</rosparam>
    <param name="phase_space_flat" value="true"/>
    <param name="phase_space_columns" value="2"/>
    <param name="phase_space_scale" value="1.0"/>
  </group>

  <node pkg="kiwi_controller" type="kiwi_world_sim" name="kiwi_world_sim" output="screen" required="true">
    <rosparam command="load" file="$(arg goals)"/>   <!-- ~start: odom's origin in map -->
    <param name="world_file" value="$(arg world)"/>
    <param name="scan_rate_hz" value="10.0"/>
  </node>

  <include file="$(find kiwi_controller)/launch/$(arg planner)_planner.launch">
    <arg name="goal_file" value="$(arg goals)"/>
  </include>

  <node if="$(arg summary)" pkg="kiwi_controller" type="kiwi_demo_summary" name="kiwi_demo_summary" output="screen" required="true">
    <param name="status_topic" value="/kiwi_planner/status"/>
    <param name="timeout_s" value="$(arg timeout_s)"/>
    <param name="exit_after_summary" value="$(arg exit_after_summary)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find kiwi_controller)/config/demo.rviz"/>
</launch>
