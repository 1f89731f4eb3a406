<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mlg_msgs</name>
  <version>0.4.0</version>
  <description>
    Messages, services and actions of mlg, the quasi-static analysis of an aircraft main
    landing gear: gear parameters and equilibrium states, branch points, folds and branch
    summaries of retraction sweeps, actuator designs, the SolveEquilibrium service and the Sweep
    and Design actions.
  </description>
  <maintainer email="mlg-maintainers@example.com">mlg maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
