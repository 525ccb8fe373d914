<!-- kiwi_nd_navigator (MRPT 2.5 Nearness-Diagram navigation) as /kiwi_planner: odom, scan and
     kiwi_controller/limits in, cmd_vel out, inside the live limits (docs/planners.md).
     roslaunch kiwi_controller nd_planner.launch [goal_file:=config/demo_goals.yaml] [params:=config/demo_nd.yaml]
     Args:
       goal_file  goal sequence (start: and goals:, in map), default config/demo_goals.yaml
       params     the planner's parameters, default config/demo_nd.yaml -->
<launch>
  <arg name="goal_file" default="$(find kiwi_controller)/config/demo_goals.yaml"/>
  <arg name="params" default="$(find kiwi_controller)/config/demo_nd.yaml"/>
  <node pkg="kiwi_controller" type="kiwi_nd_navigator" name="kiwi_planner" output="screen">
    <rosparam command="load" file="$(arg params)"/>
    <param name="goal_file" value="$(arg goal_file)"/>
  </node>
</launch>
