<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>socialdqn_common</name>
  <version>0.1.0</version>
  <description>The vocabulary the SocialDQN nodes share: topic names, wire records, QoS and the node runtime; the messages themselves are the socialdqn_msgs interface package (msg_defs/).</description>
  <maintainer email="socialdqn@example.org">SocialDQN ROS 2 maintainers</maintainer>
  <license>GPL-3.0-only</license>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>socialdqn_msgs</exec_depend>
  <exec_depend>hri_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
