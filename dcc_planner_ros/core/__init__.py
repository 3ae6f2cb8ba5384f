"""The planning core, in four rooms that import only the rooms before them: model (the robot),
problem (the DCC problem from named terms), solvers (built from a problem), planning (the policies
and the receding-horizon loop), with settings beside them. It imports no ROS package at all
(test_core_without_ros.py)."""
