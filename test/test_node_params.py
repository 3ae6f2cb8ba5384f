"""The node declares the schema's parameters and refuses a bad params file with key and file named."""

import subprocess
import sys
import textwrap


def test_bad_params_file_stops_node_naming_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(textwrap.dedent("""\
        dcc_planner:
          ros__parameters:
            contact:
              dcc_gain: -5.0
        """))
    out = subprocess.run([sys.executable, "-m", "dcc_planner_ros.ros.node", "--ros-args", "--params-file", str(bad)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "contact.dcc_gain" in out.stderr and str(bad) in out.stderr


def test_unknown_key_stops_node(tmp_path):
    bad = tmp_path / "typo.yaml"
    bad.write_text("dcc_planner:\n  ros__parameters:\n    weights:\n      swng: 1.0\n")
    out = subprocess.run([sys.executable, "-m", "dcc_planner_ros.ros.node", "--ros-args", "--params-file", str(bad)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "weights.swng" in out.stderr


def test_the_node_declares_what_it_reads_and_takes_the_shared_params_file(ros_domain):
    """The shipped params file holds the command line's walk.* and toy.* too: the node takes the file,
    declares its own groups with their descriptions, and leaves the others undeclared."""
    import rclpy

    from dcc_planner_ros.core.settings import NODE_GROUPS, PARAMETERS, robot_config_path
    from dcc_planner_ros.ros.node import PlannerNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain(),
               args=["--ros-args", "--params-file", str(robot_config_path("icub")), "-p", "node.log:=''"])
    node = PlannerNode(context=ctx)
    try:
        for name, spec in PARAMETERS.items():
            assert node.has_parameter(name) == (name.split(".")[0] in NODE_GROUPS), name
        assert not node.has_parameter("walk.max_cycles") and not node.has_parameter("toy.knots")
        described = node.describe_parameters(["solver.rti_steps"])[0]
        assert "SQP steps" in described.description and described.integer_range[0].from_value == 1
        assert node.settings.solver.mode == "converged"
    finally:
        node.close()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
