cmake_minimum_required(VERSION 3.0.2)
project(agv_docking)

# Pure-Python package: rosrun/roslaunch find nodes/*.py, launch/ and config/ through
# ROS_PACKAGE_PATH (the project's environment puts this repository on it).
find_package(catkin REQUIRED COMPONENTS rospy std_msgs sensor_msgs nav_msgs std_srvs)
catkin_package()
