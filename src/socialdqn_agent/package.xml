<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>socialdqn_agent</name>
  <version>0.1.0</version>
  <description>SocialDQN: Q-network, replay, DQN learner, training/evaluation CLI and the agent node.</description>
  <maintainer email="socialdqn@example.org">SocialDQN ROS 2 maintainers</maintainer>
  <license>GPL-3.0-only</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>sim_human</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>hri_perception</exec_depend>
  <exec_depend>socialdqn_common</exec_depend>
  <exec_depend>socialdqn_data</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
