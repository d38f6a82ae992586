<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>plansys2_msgs</name>
  <version>2.0.12</version>
  <description>The subset of PlanSys2's plansys2_msgs (Plan, PlanItem, ActionExecutionInfo) that oeg_ros follows;
    field lists as in PlanSys2 jazzy-devel. Built by oeg_ros's ./dev into its virtual environment.</description>
  <maintainer email="oeg-ros@example.org">oeg_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
