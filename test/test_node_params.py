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
