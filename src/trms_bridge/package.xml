<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trms_bridge</name>
  <version>0.1.0</version>
  <description>Hardware bridge for the physical TRMS: serial protocol, device emulator.</description>
  <maintainer email="trms-stack@users.noreply.invalid">TRMS stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>trms_common</exec_depend>
  <exec_depend>trms_interface</exec_depend>
  <exec_depend>trms_plant</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-serial</exec_depend>

  <test_depend>python3-hypothesis-pip</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
