<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trms_analysis</name>
  <version>0.1.0</version>
  <description>MCAP recording, bag replay, metrics, reports and plots for TRMS runs.</description>
  <maintainer email="trms-stack@users.noreply.invalid">TRMS stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>trms_common</exec_depend>
  <exec_depend>trms_plant</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-lz4-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-websockets-pip</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-zstandard-pip</exec_depend>

  <test_depend>python3-hypothesis-pip</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
