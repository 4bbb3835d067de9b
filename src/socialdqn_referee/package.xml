<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>socialdqn_referee</name>
  <version>0.1.0</version>
  <description>The SocialDQN referee study: scenarios exported from bags, the referees' web page, Table 2.</description>
  <maintainer email="socialdqn@example.org">SocialDQN ROS 2 maintainers</maintainer>
  <license>GPL-3.0-only</license>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-flask</exec_depend>
  <exec_depend>socialdqn_common</exec_depend>
  <exec_depend>socialdqn_data</exec_depend>
  <exec_depend>socialdqn_agent</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
