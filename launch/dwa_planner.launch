<!-- kiwi_dwa_planner as /kiwi_planner (docs/planners.md).
     roslaunch kiwi_controller dwa_planner.launch [goal_file:=config/demo_goals.yaml] -->
<launch>
  <arg name="goal_file" default="$(find kiwi_controller)/config/demo_goals.yaml"/>
  <arg name="params" default="$(find kiwi_controller)/config/demo_dwa.yaml"/>
  <node pkg="kiwi_controller" type="kiwi_dwa_planner" name="kiwi_planner" output="screen">
    <rosparam command="load" file="$(arg params)"/>
    <param name="goal_file" value="$(arg goal_file)"/>
  </node>
</launch>
