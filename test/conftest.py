"""Shared fixtures: robots and their symbolic models are built once per session."""

import os

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def icub_settings():
    from dcc_planner_ros.settings import load_robot_settings
    return load_robot_settings("icub")


@pytest.fixture(scope="session")
def icub(icub_settings):
    from dcc_planner_ros.robot_model import RobotModel
    return RobotModel(icub_settings.robot)


@pytest.fixture(scope="session")
def icub_symbolic(icub):
    from dcc_planner_ros.symbolic_model import SymbolicModel
    return SymbolicModel(icub)
