<?xml version="1.0"?>
<package format="2">
  <name>geometry_msgs</name>
  <version>0.0.0</version>
  <description>The geometry_msgs messages pico-base-ros speaks (a subset, vendored so that building needs no ROS).</description>
  <maintainer email="pico@example.invalid">pico</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
