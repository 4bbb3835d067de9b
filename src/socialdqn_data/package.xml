<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>socialdqn_data</name>
  <version>0.1.0</version>
  <description>SocialDQN's recorded data: the recorder node, the bag writer and reader, the offline dataset.</description>
  <maintainer email="socialdqn@example.org">SocialDQN ROS 2 maintainers</maintainer>
  <license>GPL-3.0-only</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>hri_perception</exec_depend>
  <exec_depend>socialdqn_common</exec_depend>
  <exec_depend>socialdqn_msgs</exec_depend>
  <exec_depend>hri_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
