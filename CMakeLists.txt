cmake_minimum_required(VERSION 3.0.2)
project(agv_docking)

# Python package: rosrun/roslaunch find nodes/*.py, launch/ and config/ through
# ROS_PACKAGE_PATH (the project's environment puts this repository on it). The action
# messages are declared here for a catkin workspace; scripts/setup.sh generates the same
# messages without one (scripts/gen_actions.py, Debian's genpy, into devel/).
find_package(catkin REQUIRED COMPONENTS
  rospy std_msgs sensor_msgs nav_msgs std_srvs actionlib_msgs message_generation)
add_action_files(DIRECTORY action FILES Dock.action Undock.action)
generate_messages(DEPENDENCIES actionlib_msgs std_msgs)
catkin_package(CATKIN_DEPENDS message_runtime actionlib_msgs)
