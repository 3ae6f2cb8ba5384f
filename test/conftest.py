"""Shared fixtures: robots and their symbolic models are built once per session."""

import itertools
import os
import random

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def ros_domain():
    """A callable giving a DDS domain of this test process's own for each call: pytest-xdist's workers
    (``make test`` runs two) take disjoint ranges of 100-199, so two tests running at once never
    share a domain, and one process never repeats one."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    index = int(worker[2:]) if worker[2:].isdigit() else 0
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    width = 100 // max(count, 1)
    start = 100 + (index % max(count, 1)) * width
    offset = random.randrange(width)
    numbers = itertools.count()
    return lambda: start + (offset + next(numbers)) % width


@pytest.fixture(scope="session")
def icub_settings():
    from dcc_planner_ros.core.settings import load_robot_settings
    return load_robot_settings("icub")


@pytest.fixture(scope="session")
def icub(icub_settings):
    from dcc_planner_ros.core.model.robot_model import RobotModel
    return RobotModel(icub_settings.robot)


@pytest.fixture(scope="session")
def icub_symbolic(icub):
    from dcc_planner_ros.core.model.symbolic_model import SymbolicModel
    return SymbolicModel(icub)


@pytest.fixture(scope="session")
def standing_references(icub):
    """References that keep the robot standing where it is at chi0, or move its CoM at `com_velocity`."""
    import numpy as np

    from dcc_planner_ros.core.problem.layout import References

    def make(problem, chi0, com_velocity=(0.0, 0.0, 0.0)):
        R = icub.frame_placement(icub.standing_configuration(), icub.settings.orientation_frame).rotation
        v = np.asarray(com_velocity, dtype=float)
        # the horizon-end CoM target (weights.terminal_com) where that velocity takes the CoM in the horizon
        com_target = problem.X.get_np(chi0, "com")[:2] + v[:2] * problem.N * problem.dt
        return References(centroid_target=problem.points(chi0)[:2].mean(axis=1), foot_yaw=0.0,
                          com_velocity=v, travel_yaw=0.0, frame_rotation=R, com_target=com_target)
    return make


@pytest.fixture(scope="session")
def icub_problem(icub, icub_settings, icub_symbolic):
    """The default iCub problem, built once (its compiled code is cached on disk)."""
    from dcc_planner_ros.core.problem.ocp import DCCProblem
    return DCCProblem(icub, icub_settings, icub_symbolic)
