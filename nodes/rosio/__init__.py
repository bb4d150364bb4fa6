"""ROS adapters: parameters -> configs (pure, ``params``) and messages (``convert``, rospy)."""
