"""The planning core imports no ROS package at all (no rclpy, no message or interface package), and the
applications that run without ROS (walk, bench, replay, the toy) never import rclpy."""

import pkgutil
import subprocess
import sys
from pathlib import Path

import dcc_planner_ros

# the core: robot model, symbolic model, complementarity, the OCP, the planner and its plan data
CORE = ["settings", "robot_model", "symbolic_model", "complementarity", "ocp", "structured_nlp", "codegen",
        "planner_state", "plan_library", "receding_horizon", "plan_data", "plan_output", "planning_core",
        "progress"]
# the ROS adapters (they convert messages or speak DDS) and the applications
ADAPTERS = ["node", "node_topics", "mock_robot", "mcap_log"]
APPLICATIONS = ["cli", "walk", "demo", "replay", "bench", "solver_bench", "model_check", "toy_problem", "toy_study",
                "plan_library_build"]
NO_RCLPY = ["walk", "replay", "bench", "solver_bench", "model_check", "toy_problem", "toy_study", "mcap_log",
            "node_topics", "plan_library_build"]

ROS = "('rclpy', 'rosidl_runtime_py', 'rosidl_parser', 'builtin_interfaces', 'rcl_interfaces')"


def _imports_ros(modules: list[str], extra: str = "", only_rclpy: bool = False) -> str:
    """The ROS modules that importing `modules` loads ('' if none), in a fresh interpreter."""
    test = "m.split('.')[0] in ('rclpy',)" if only_rclpy else \
        f"(m.split('.')[0] in {ROS} or m.split('.')[0].endswith(('_msgs', '_interfaces')))"
    code = ("import sys\n" + extra + "".join(f"import dcc_planner_ros.{m}\n" for m in modules)
            + f"print(sorted(m for m in sys.modules if {test}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return out.strip().strip("[]")


def test_every_module_is_in_a_layer():
    found = {m.name for m in pkgutil.iter_modules([str(Path(dcc_planner_ros.__file__).parent)])}
    assert found == set(CORE) | set(ADAPTERS) | set(APPLICATIONS), found ^ (set(CORE) | set(ADAPTERS) | set(APPLICATIONS))


def test_the_core_imports_no_ros_package():
    assert _imports_ros(CORE) == ""


def test_the_check_sees_a_message_package_imported_by_a_core_module():
    # the same check, with a message import slipped in before the core: it must name it
    assert "std_msgs" in _imports_ros(CORE, extra="import std_msgs.msg\n")


def test_the_applications_without_ros_never_import_rclpy():
    assert _imports_ros(NO_RCLPY, only_rclpy=True) == ""
