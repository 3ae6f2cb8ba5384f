<?xml version="1.0"?>
<!-- The DCC planner node with a robot's params file, and optionally the mock robot that follows its
     references (ros2 launch dcc_planner_ros dcc_planner.launch.xml robot:=icub mock_robot:=true) -->
<launch>
  <arg name="robot" default="icub" description="robot name: config/ROBOT.yaml of the package (icub, talos)"/>
  <arg name="params_file" default="$(find-pkg-share dcc_planner_ros)/config/$(var robot).yaml"
       description="the planner's params file (/**: ros__parameters: ...)"/>
  <arg name="use_sim_time" default="false" description="follow /clock (a simulator's, or the mock robot's in lockstep)"/>
  <arg name="mock_robot" default="false" description="also start the kinematic mock robot, in real time"/>
  <arg name="namespace" default="" description="namespace of the planner and the mock robot"/>

  <group>
    <push-ros-namespace namespace="$(var namespace)"/>
    <node pkg="dcc_planner_ros" exec="planner_node" name="dcc_planner" output="screen">
      <param from="$(var params_file)"/>
      <param name="use_sim_time" value="$(var use_sim_time)"/>
    </node>
    <node pkg="dcc_planner_ros" exec="mock_robot" name="mock_robot" output="screen" if="$(var mock_robot)">
      <param name="robot_params" value="$(var params_file)"/>
      <param name="use_sim_time" value="$(var use_sim_time)"/>
    </node>
  </group>
</launch>
