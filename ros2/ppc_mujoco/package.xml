<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ppc_mujoco</name>
  <version>0.1.0</version>
  <description>The message definitions of ppc-mujoco recordings (/ppc/step: ppc_mujoco/msg/Step, /ppc/events: ppc_mujoco/msg/Event), so that ros2 bag and ROS 2 tools decode them.</description>
  <maintainer email="noreply@example.com">ppc-mujoco contributors</maintainer>
  <license>MIT</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
