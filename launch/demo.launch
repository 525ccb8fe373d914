<!-- Planner demo: simulator + controller (sim.launch) + the world (laser, collisions) + a
     local planner driving a goal sequence through the cluttered room.
     roslaunch kiwi_controller demo.launch [planner:=nd|dwa] [rviz:=false]
                                           [world:=config/demo_world.yaml] [goals:=config/demo_goals.yaml]
     Headless, kiwi_demo_summary prints progress and a final summary. -->
<launch>
  <arg name="planner" default="dwa"/>
  <arg name="rviz" default="false"/>
  <arg name="config" default="$(find kiwi_controller)/config/ethon.yaml"/>
  <arg name="can_interface" default="udp://239.255.0.1:30000"/>
  <arg name="world" default="$(find kiwi_controller)/config/demo_world.yaml"/>
  <arg name="goals" default="$(find kiwi_controller)/config/demo_goals.yaml"/>

  <include file="$(find kiwi_controller)/launch/sim.launch">
    <arg name="config" value="$(arg config)"/>
    <arg name="can_interface" value="$(arg can_interface)"/>
    <arg name="rviz" value="false"/>
  </include>

  <node pkg="kiwi_controller" type="kiwi_world_sim" name="kiwi_world_sim" output="screen" required="true">
    <param name="world_file" value="$(arg world)"/>
    <param name="scan_rate" value="10.0"/>
  </node>

  <include file="$(find kiwi_controller)/launch/planner_$(arg planner).launch">
    <arg name="goal_file" value="$(arg goals)"/>
  </include>

  <node pkg="kiwi_controller" type="kiwi_demo_summary" name="kiwi_demo_summary" output="screen">
    <param name="status_topic" value="/kiwi_planner/status"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find kiwi_controller)/config/demo.rviz"/>
</launch>
