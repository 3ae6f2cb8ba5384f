"""The layers in the folders: the planning core (dcc_planner_ros/core) and the physics simulation with its
whole-body controller (dcc_planner_ros/sim) import no ROS package at all (no rclpy, no message or
interface package), and the applications that run without ROS (dcc_planner_ros/apps:
walk, bench, replay, the toy) never import rclpy; only the adapters (dcc_planner_ros/ros) and the
command line's node and demo subcommands speak DDS."""

import pkgutil
import subprocess
import sys
from pathlib import Path

import dcc_planner_ros

PACKAGE = Path(dcc_planner_ros.__file__).parent


def _modules(layer: str) -> list[str]:
    return [f"{layer}.{m.name}" for m in pkgutil.iter_modules([str(PACKAGE / layer)])]


CORE = _modules("core")
SIM = _modules("sim")
NO_RCLPY = [m for m in _modules("apps") if m not in ("apps.cli", "apps.demo")] + ["ros.mcap_log", "ros.node_topics"]
ROS = "('rclpy', 'rosidl_runtime_py', 'rosidl_parser', 'builtin_interfaces', 'rcl_interfaces')"


def _imports_ros(modules: list[str], extra: str = "", only_rclpy: bool = False) -> str:
    """The ROS modules that importing `modules` loads ('' if none), in a fresh interpreter."""
    test = "m.split('.')[0] in ('rclpy',)" if only_rclpy else \
        f"(m.split('.')[0] in {ROS} or m.split('.')[0].endswith(('_msgs', '_interfaces')))"
    code = ("import sys\n" + extra + "".join(f"import dcc_planner_ros.{m}\n" for m in modules)
            + f"print(sorted(m for m in sys.modules if {test}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return out.strip().strip("[]")


def test_the_package_is_its_layers():
    assert {m.name for m in pkgutil.iter_modules([str(PACKAGE)])} == {"core", "ros", "apps", "sim"}
    assert {"core.ocp", "core.receding_horizon", "core.planning_core", "core.plan_data"} <= set(CORE)


def test_the_core_imports_no_ros_package():
    assert _imports_ros(CORE) == ""


def test_the_simulation_imports_no_ros_package():
    assert {"sim.physics_model", "sim.whole_body_qp"} <= set(SIM)
    assert _imports_ros(SIM) == ""


def test_the_check_sees_a_message_package_imported_by_a_core_module():
    # the same check, with a message import slipped in before the core: it must name it
    assert "std_msgs" in _imports_ros(CORE, extra="import std_msgs.msg\n")


def test_the_applications_without_ros_never_import_rclpy():
    assert _imports_ros(NO_RCLPY, only_rclpy=True) == ""
