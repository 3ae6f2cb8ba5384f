"""The node's topics: names, message types and QoS, in one place (node, walk log, tests)."""

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, WrenchStamped
from nav_msgs.msg import Path
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

INPUT_TOPICS = {"joint_states": ("sensor_msgs/msg/JointState", "sensor_data"),
                "odom": ("nav_msgs/msg/Odometry", "sensor_data"),
                "goal_pose": ("geometry_msgs/msg/PoseStamped", "reliable")}
OUTPUT_TOPICS = {
    "dcc_planner/joint_trajectory": JointTrajectory, "dcc_planner/joint_velocity_command": Float64MultiArray,
    "dcc_planner/contact_points": MultiDOFJointTrajectory, "dcc_planner/contact_forces": Float64MultiArray,
    "dcc_planner/left_foot_wrench": WrenchStamped, "dcc_planner/right_foot_wrench": WrenchStamped,
    "dcc_planner/footsteps": PoseArray, "dcc_planner/com_trajectory": Path,
    "dcc_planner/markers": MarkerArray, "dcc_planner/base_trajectory": MultiDOFJointTrajectory,
    "dcc_planner/centroidal_momentum": Float64MultiArray,
    "dcc_planner/status": DiagnosticArray}


def type_string(cls) -> str:
    """'pkg/msg/Type' of a message class."""
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def declare_topics(log) -> None:
    """Every input and output topic of the node in an McapLog, with its type and offered QoS."""
    for topic, (msgtype, qos) in INPUT_TOPICS.items():
        log.add_topic(topic, msgtype, qos)
    for topic, cls in OUTPUT_TOPICS.items():
        log.add_topic(topic, type_string(cls), "reliable")
