<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hri_msgs</name>
  <version>2.0.0</version>
  <description>
    The ROS4HRI (REP-155) messages SocialDQN publishes, wire- and type-hash-identical to ROS4HRI's
    hri_msgs 2.0.0 (github.com/ros4hri/hri_msgs, ROS 2 branch). Built only where no hri_msgs is
    installed: on a machine with ros-jazzy-hri-msgs the real package is used instead.
  </description>
  <maintainer email="socialdqn@example.org">SocialDQN ROS 2 maintainers</maintainer>
  <license>BSD</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
