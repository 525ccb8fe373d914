<!-- kiwi_dwa_planner (the dynamic window approach) as /kiwi_planner: odom, scan and
     kiwi_controller/limits in, cmd_vel out, inside the live limits (docs/planners.md).
     roslaunch kiwi_controller dwa_planner.launch [goal_file:=config/demo_goals.yaml] [params:=config/demo_dwa.yaml]
     Args:
       goal_file  goal sequence (start: and goals:, in map), default config/demo_goals.yaml
       params     the planner's parameters, default config/demo_dwa.yaml -->
<launch>
  <arg name="goal_file" default="$(find kiwi_controller)/config/demo_goals.yaml"/>
  <arg name="params" default="$(find kiwi_controller)/config/demo_dwa.yaml"/>
  <node pkg="kiwi_controller" type="kiwi_dwa_planner" name="kiwi_planner" output="screen">
    <rosparam command="load" file="$(arg params)"/>
    <param name="goal_file" value="$(arg goal_file)"/>
  </node>
</launch>
