"""The package builds in a ROS 2 workspace with colcon and installs where `ros2 run` and
`ros2 launch` look; its launch file names only what the install has, its RViz view only topics the
node and the mock robot publish, with their types; its Python dependencies are declared."""

import ast
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent


def substitute(text: str, args: dict, share: dict) -> str:
    """A launch file's $(var NAME) and $(find-pkg-share PKG) substitutions, resolved."""
    for _ in range(3):        # an argument's default may name another argument
        text = re.sub(r"\$\(var (\w+)\)", lambda m: args[m.group(1)], text)
    return re.sub(r"\$\(find-pkg-share (\w+)\)", lambda m: str(share[m.group(1)]), text)


def check_launch_file(path: Path, install: Path) -> None:
    """Every node of the launch file is an executable of an installed package; every params file
    it reads exists, for each shipped robot."""
    root = ET.parse(path).getroot()
    assert root.tag == "launch"
    defaults = {a.get("name"): a.get("default", "") for a in root.iter("arg")}
    assert {"robot", "use_sim_time", "mock_robot"} <= set(defaults)
    share = {"dcc_planner_ros": install / "share" / "dcc_planner_ros"}
    nodes = list(root.iter("node"))
    assert {n.get("exec") for n in nodes} == {"planner_node", "mock_robot"}
    for robot in ("icub", "talos"):
        args = {**defaults, "robot": robot}
        args["params_file"] = substitute(defaults["params_file"], args, share)
        for node in nodes:
            assert node.get("pkg") == "dcc_planner_ros"
            exe = install / "lib" / node.get("pkg") / node.get("exec")
            assert exe.is_file() and os.access(exe, os.X_OK), exe
            for param in node.iter("param"):
                if param.get("from"):
                    assert Path(substitute(param.get("from"), args, share)).is_file(), (robot, param.get("from"))
                if param.get("name") == "robot_params":
                    assert Path(substitute(param.get("value"), args, share)).is_file(), (robot, param.get("value"))


def test_colcon_build_installs_planner_node(tmp_path):
    src = tmp_path / "ws" / "src" / "dcc_planner_ros"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "install", "log", "runs", "__pycache__", "*.egg-info"))
    colcon = Path(sys.executable).parent / "colcon"
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    res = subprocess.run([str(colcon), "build"],
                         cwd=tmp_path / "ws", capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    install = tmp_path / "ws" / "install" / "dcc_planner_ros"
    node = install / "lib" / "dcc_planner_ros" / "planner_node"
    assert node.is_file() and os.access(node, os.X_OK)
    assert (install / "lib" / "dcc_planner_ros" / "dcc-planner").is_file()
    share = install / "share" / "dcc_planner_ros"
    assert (share / "package.xml").is_file()
    assert (share / "config" / "icub.yaml").is_file() and (share / "config" / "talos.yaml").is_file()
    assert (install / "share" / "ament_index" / "resource_index" / "packages" / "dcc_planner_ros").is_file()
    # the installed command runs from the install space
    site = next((install / "lib").glob("python3*/site-packages"))
    env["PYTHONPATH"] = f"{site}{os.pathsep}{env.get('PYTHONPATH', '')}"
    out = subprocess.run([sys.executable, str(install / "lib" / "dcc_planner_ros" / "dcc-planner"), "--help"],
                         capture_output=True, text=True, env=env, cwd=tmp_path)
    assert out.returncode == 0 and "model-check" in out.stdout
    # the installed package finds its params files and shipped plans in its share directory
    env["AMENT_PREFIX_PATH"] = f"{install}{os.pathsep}{env.get('AMENT_PREFIX_PATH', '')}"
    out = subprocess.run([sys.executable, "-c", "import dcc_planner_ros.core.settings as s; print(s.__file__); print(s.CONFIG_DIR)"],
                         capture_output=True, text=True, env=env, cwd=tmp_path)
    module, config = out.stdout.split()
    assert Path(module).is_relative_to(site) and Path(config) == share / "config", out.stdout + out.stderr
    assert (share / "config" / "plans" / "icub-ahead.npz").is_file()
    # ros2 launch dcc_planner_ros dcc_planner.launch.xml, and the RViz view beside it
    check_launch_file(share / "launch" / "dcc_planner.launch.xml", install)
    assert (share / "rviz" / "dcc_planner.rviz").read_text() == (ROOT / "rviz" / "dcc_planner.rviz").read_text()
    # what the README tells a workspace's user to run is where it says
    readme = (ROOT / "README.md").read_text()
    named = re.findall(r"install/dcc_planner_ros/([\w/.-]+)", readme)
    assert named, "the README names no installed file"
    for rel in named:
        assert (install / rel).is_file(), rel
    for exe in re.findall(r"ros2 run dcc_planner_ros (\w+)", readme):
        assert os.access(install / "lib" / "dcc_planner_ros" / exe, os.X_OK), exe
    for launch in re.findall(r"ros2 launch dcc_planner_ros ([\w.]+)", readme):
        assert (share / "launch" / launch).is_file(), launch


RVIZ_TYPES = {"rviz_default_plugins/MarkerArray": "visualization_msgs/msg/MarkerArray",
              "rviz_default_plugins/PoseArray": "geometry_msgs/msg/PoseArray",
              "rviz_default_plugins/Path": "nav_msgs/msg/Path",
              "rviz_default_plugins/Odometry": "nav_msgs/msg/Odometry",
              "rviz_default_plugins/SetGoal": "geometry_msgs/msg/PoseStamped"}


def test_the_rviz_view_shows_topics_the_node_and_the_mock_robot_publish_with_their_types():
    from dcc_planner_ros.ros.node_topics import INPUT_TOPICS, OUTPUT_TOPICS, type_string
    published = {t: type_string(cls) for t, cls in OUTPUT_TOPICS.items()}
    published.update({t: INPUT_TOPICS[t][0] for t in ("joint_states", "odom")})    # the mock robot's
    view = yaml.safe_load((ROOT / "rviz" / "dcc_planner.rviz").read_text())
    manager = view["Visualization Manager"]
    shown = [d for d in manager["Displays"] if "Topic" in d] + [t for t in manager["Tools"] if "Topic" in t]
    assert {d["Class"] for d in shown} == set(RVIZ_TYPES)
    for d in shown:
        topic = d["Topic"]["Value"].lstrip("/")
        if d["Class"] == "rviz_default_plugins/SetGoal":      # the goal tool sends what the node takes
            assert topic == "goal_pose" and INPUT_TOPICS[topic][0] == RVIZ_TYPES[d["Class"]]
            continue
        assert published.get(topic) == RVIZ_TYPES[d["Class"]], (d["Name"], topic)
        # sensor-data QoS (best effort) for the robot's state, reliable for the references
        sensor = topic in INPUT_TOPICS and INPUT_TOPICS[topic][1] == "sensor_data"
        assert d["Topic"]["Reliability Policy"] == ("Best Effort" if sensor else "Reliable"), d["Name"]
    assert manager["Global Options"]["Fixed Frame"] == "world"


def test_the_runtime_requirements_are_the_development_pins_and_cover_every_import():
    pins = {}
    for name in ("requirements.txt", "requirements-runtime.txt"):
        pins[name] = dict(line.split("==") for line in (ROOT / name).read_text().splitlines()
                          if line and not line.startswith("#"))
    runtime, development = pins["requirements-runtime.txt"], pins["requirements.txt"]
    assert all(development.get(k) == v for k, v in runtime.items()), "a runtime pin differs from requirements.txt"
    # every third-party module the package imports, but ROS's own (from the ROS install or PyPI's ros-jazzy-*)
    modules = set()
    for path in [*(ROOT / "dcc_planner_ros").rglob("*.py"), *(ROOT / "msg_conversion").rglob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                modules |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                modules.add(node.module.split(".")[0])
    ros = {"rclpy", "ament_index_python", "builtin_interfaces", "std_msgs", "geometry_msgs", "sensor_msgs", "nav_msgs",
           "trajectory_msgs", "visualization_msgs", "diagnostic_msgs", "rosgraph_msgs", "rcl_interfaces"}
    distribution = {"numpy": "numpy", "casadi": "casadi", "pinocchio": "pin", "matplotlib": "matplotlib",
                    "rosbags": "rosbags", "mcap": "mcap", "yaml": "PyYAML", "mujoco": "mujoco",
                    "proxsuite": "proxsuite", "example_robot_data": "example-robot-data"}
    third_party = {m for m in modules - ros - set(sys.stdlib_module_names) - {"dcc_planner_ros", "msg_conversion"}}
    assert third_party <= set(distribution), third_party - set(distribution)
    assert {distribution[m] for m in third_party} <= set(runtime)
    # package.xml declares the ROS packages it runs with, and the Python ones by rosdep key
    declared = {e.text for e in ET.parse(ROOT / "package.xml").getroot().iter("exec_depend")}
    assert ros <= declared, ros - declared
    for m in third_party:
        assert any(m.replace("_", "-") in key or distribution[m] in key or (m == "yaml" and key == "python3-yaml")
                   for key in declared), m
