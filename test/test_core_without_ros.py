"""The planning core never imports rclpy: it runs where ROS is not installed."""

import subprocess
import sys

CORE = ["settings", "robot_model", "symbolic_model", "model_check", "codegen", "progress", "bench",
        "complementarity", "toy_problem", "toy_study", "ocp", "structured_nlp", "planner_state",
        "receding_horizon", "plan_output", "planning_core", "walk", "mcap_log", "replay", "node_topics"]


def test_core_modules_do_not_import_rclpy():
    code = ("import sys\n"
            + "".join(f"import dcc_planner_ros.{m}\n" for m in CORE)
            + "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rosidl_runtime_py')]\n"
            + "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True)
