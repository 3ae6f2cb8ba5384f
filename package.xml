<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dcc_planner_ros</name>
  <version>0.1.0</version>
  <description>
    Receding-horizon footstep and whole-body motion planner for humanoid robots with
    Dynamic Complementarity Conditions (DCC), as an rclpy node, a replay tool and a CLI.
  </description>
  <maintainer email="dcc-planner@example.org">dcc_planner_ros developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- ros2 launch dcc_planner_ros dcc_planner.launch.xml; rviz2 -d share/dcc_planner_ros/rviz/dcc_planner.rviz -->
  <exec_depend>ros2launch</exec_depend>

  <!-- Python packages: rosdep keys where they exist; every one of them, pinned, is in
       requirements-runtime.txt (pip install -r requirements-runtime.txt beside a system Jazzy) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>example-robot-data</exec_depend>
  <exec_depend>python3-casadi-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>
  <exec_depend>python3-proxsuite-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <test_depend>python3-colcon-core</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
