"""The plans tracked through physics: the robot in MuJoCo and the inner whole-body QP controller.

Like the planning core, this layer imports no ROS package."""
