"""The package builds in a ROS 2 workspace with colcon and installs where `ros2 run` looks."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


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
