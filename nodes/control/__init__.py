"""Pure, batched control: PID, geometry, filters, wheel control and the docking controller.

Every function works on numpy arrays of shape (N,) (or (N, k)) for N robots; time steps are
arguments. Nothing here imports ROS or reads a clock.
"""
