<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypenamespace="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hopper_actuator</name>
  <version>0.1.0</version>
  <description>
    Hydraulic servo actuator with a miniature gas accumulator for a hopping leg:
    physics core, simulator and ROS 2 node (Rust), and the package's ROS 2 interfaces.
  </description>
  <maintainer email="hopper-actuator@example.com">hopper_actuator maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <!-- msg/*.msg and srv/*.srv use std_msgs/Header (builtin_interfaces/Time). -->
  <depend>std_msgs</depend>
  <depend>builtin_interfaces</depend>
  <!-- action/Hop.action: rosidl's action types use action_msgs (GoalInfo, CancelGoal,
       GoalStatusArray) and unique_identifier_msgs (UUID). -->
  <depend>action_msgs</depend>
  <depend>unique_identifier_msgs</depend>

  <!-- The Rust node serves the standard parameter services and publishes /clock in lock-step. -->
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- ~/reset; robot_description, joint_states, tf (published by hopper_node itself). -->
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <!-- /diagnostics. -->
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
