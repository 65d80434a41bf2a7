<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trms_bringup</name>
  <version>0.1.0</version>
  <description>The trms command line, scenario loading, the graph launcher, the container and the ROS launch file.</description>
  <maintainer email="trms-stack@users.noreply.invalid">TRMS stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>trms_analysis</exec_depend>
  <exec_depend>trms_bridge</exec_depend>
  <exec_depend>trms_common</exec_depend>
  <exec_depend>trms_engines</exec_depend>
  <exec_depend>trms_interface</exec_depend>
  <exec_depend>trms_control</exec_depend>
  <exec_depend>trms_estimation</exec_depend>
  <exec_depend>trms_plant</exec_depend>
  <exec_depend>trms_studies</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-argcomplete</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
