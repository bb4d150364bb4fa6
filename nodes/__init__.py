"""AGV wall docking: a pure control and simulation core plus the ROS 1 nodes that run it.

``nodes.control`` and ``nodes.sim`` are pure Python/numpy (no ROS, no clock); the rospy
nodes and the ``agv-sim`` command are thin adapters around them.
"""
