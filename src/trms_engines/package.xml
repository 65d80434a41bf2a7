<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trms_engines</name>
  <version>0.1.0</version>
  <description>The TRMS in process, no ROS: one run (the in-process engine) and N runs advanced together (the batch engine), from a validated run configuration.</description>
  <maintainer email="trms-stack@users.noreply.invalid">TRMS stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>trms_analysis</exec_depend>
  <exec_depend>trms_common</exec_depend>
  <exec_depend>trms_control</exec_depend>
  <exec_depend>trms_estimation</exec_depend>
  <exec_depend>trms_interface</exec_depend>
  <exec_depend>trms_plant</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
