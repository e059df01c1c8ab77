<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pursuit</name>
  <version>0.1.0</version>
  <description>The ROS 2 nodes of the multi-agent cooperative pursuit system: world, organizer, pursuer, evader and the visualizer (Rust, ros2-client on RustDDS), and launch/paper.launch.py.</description>
  <maintainer email="maintainers@pursuit.invalid">Pursuit maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- The Rust types are generated from pursuit_msgs' .msg files at cargo build time; the
       ROS package is needed beside the nodes for rclpy, ros2 topic echo and ros2 bag. -->
  <depend>pursuit_msgs</depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
