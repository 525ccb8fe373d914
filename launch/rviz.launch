<!-- rviz alone, with config/kiwi.rviz (fixed frame odom): the robot model if robot_description
     is set, TF, the odometry (odom, sim/ground_truth) and the phase-space markers
     (kiwi_controller/phase_space) of a controller already running (docs/design_tool.md).
     roslaunch kiwi_controller rviz.launch [demo:=false] [robot_config:=ROBOT.yaml] [rviz_config:=FILE.rviz]
     Args:
       demo          true: also kiwi_phase_space_demo, which publishes the markers for
                     robot_config with a slowly turning requested twist and an identity
                     odom → base_link, so the view works without the controller; default false
       robot_config  robot YAML for the demo publisher, default config/ethon.yaml
       rviz_config   default config/kiwi.rviz -->
<launch>
  <arg name="demo" default="false"/>
  <arg name="robot_config" default="$(find kiwi_controller)/config/ethon.yaml"/>
  <arg name="rviz_config" default="$(find kiwi_controller)/config/kiwi.rviz"/>

  <node pkg="rviz" type="rviz" name="rviz" args="-d $(arg rviz_config)" required="true"/>

  <node if="$(arg demo)" pkg="kiwi_controller" type="kiwi_phase_space_demo" name="kiwi_phase_space_demo" output="screen">
    <!-- The YAML's top-level robot: map becomes ~robot. -->
    <rosparam command="load" file="$(arg robot_config)"/>
  </node>
</launch>
