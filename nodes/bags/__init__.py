"""ROS 1 wire format, driver-neutral messages and trial bag writing (rosbags; no rospy).

Used by both drivers (the headless ``agv-sim`` and the ROS nodes); imports nothing of the
simulator, so the robot's docking node can publish through it.
"""
