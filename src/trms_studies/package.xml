<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trms_studies</name>
  <version>0.1.0</version>
  <description>The studies of the TRMS on the engines, no ROS: Monte Carlo over perturbed plants, gain tuning, the reproduction of the paper's cases and the grey-box identification of a rig from its bags.</description>
  <maintainer email="trms-stack@users.noreply.invalid">TRMS stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>trms_analysis</exec_depend>
  <exec_depend>trms_common</exec_depend>
  <exec_depend>trms_control</exec_depend>
  <exec_depend>trms_engines</exec_depend>
  <exec_depend>trms_plant</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
