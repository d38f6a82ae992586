<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>oeg_ros</name>
  <version>0.1.0</version>
  <description>Online explanation generation: a ROS 2 explainer that tells a human the smallest part of the robot's model that makes its next action make sense.</description>
  <maintainer email="oeg-ros@example.org">oeg_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-jsonschema</exec_depend>
  <exec_depend>python3-fastjsonschema</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- plansys2_bridge and source:=plansys2 only: PlanSys2's own messages (./dev builds a copy into .venv) -->
  <exec_depend>plansys2_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-aiohttp</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- display speak:=true: espeak-ng -->
  <exec_depend>espeak-ng</exec_depend>
  <!-- narration's grammar (core/grammar.py): articles and plurals -->
  <exec_depend>python3-inflect</exec_depend>
  <!-- unified-planning, up-fast-downward, up-symk, mcap, mcap-ros2-support, dask, distributed and
       lemminflect come from PyPI (see requirements.txt) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
