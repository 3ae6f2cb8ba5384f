"""dcc_planner_ros: an ament_python package (colcon build) that also installs with pip."""

from glob import glob

from setuptools import setup

PACKAGE = "dcc_planner_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    # the core's four rooms are sub-packages of core
    packages=[PACKAGE, f"{PACKAGE}.core",
              *(f"{PACKAGE}.core.{room}" for room in ("model", "problem", "solvers", "planning")),
              f"{PACKAGE}.ros", f"{PACKAGE}.apps", f"{PACKAGE}.sim", "msg_conversion"],
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/plans", glob("config/plans/*.npz")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.xml")),
        (f"share/{PACKAGE}/rviz", glob("rviz/*.rviz")),
        (f"share/{PACKAGE}/bags", [p for p in glob("bags/*") if not p.endswith("/")]),
    ],
    package_data={PACKAGE: ["py.typed"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="dcc_planner_ros developers",
    maintainer_email="dcc-planner@example.org",
    description="Receding-horizon DCC footstep and whole-body planner for humanoids (ROS 2 Jazzy)",
    license="BSD-3-Clause",
    tests_require=["pytest"],
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "dcc-planner = dcc_planner_ros.apps.cli:main",
            "planner_node = dcc_planner_ros.ros.node:main",
            "mock_robot = dcc_planner_ros.ros.mock_robot:main",
        ],
    },
)
