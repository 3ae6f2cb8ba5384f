"""Offline replay of the bag in bags/: the same plans every time, from the plain .mcap and from a
rosbag2 folder (sqlite3 storage, other topic names) alike; the output read back."""

import subprocess
import sys
from pathlib import Path

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

BAG = Path(__file__).resolve().parent.parent / "bags" / "icub_goal_1m.mcap"
PLANS = 2


def _replay(bag: Path, out: Path, *extra: str) -> str:
    r = subprocess.run([sys.executable, "-m", "dcc_planner_ros.apps.cli", "replay", str(bag), "--out", str(out),
                        "--max-plans", str(PLANS), *extra], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    line = r.stdout.strip().splitlines()[-1]
    assert line.startswith(f"{PLANS} plans"), line
    return line.split("plan digest ")[1].split(";")[0]


def _sqlite_copy(src: Path, dst: Path, rename: dict) -> None:
    """The bag's state and goal topics, renamed, in a rosbag2 folder with sqlite3 storage."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([src], default_typestore=ts) as reader, \
            Writer(dst, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conns = {}
        for c in reader.connections:
            if c.topic in rename:
                conns[c.id] = writer.add_connection(rename[c.topic], c.msgtype, typestore=ts)
        for c, t, raw in reader.messages(connections=[c for c in reader.connections if c.topic in rename]):
            writer.write(conns[c.id], t, raw)


def test_the_bag_replays_to_identical_plans_from_mcap_and_from_a_sqlite3_folder(tmp_path):
    # two replays in two processes, of the same recording in two storage formats, give the same
    # plans: the replay is deterministic and reads both formats alike
    first = _replay(BAG, tmp_path / "a.mcap")
    rename = {"joint_states": "/robot/joint_states", "odom": "/robot/odom", "goal_pose": "/goal"}
    folder = tmp_path / "bag_sqlite"
    _sqlite_copy(BAG, folder, rename)
    assert (folder / "metadata.yaml").exists()
    second = _replay(folder, tmp_path / "c.mcap", "--topic", "joint_states:=/robot/joint_states",
                    "--topic", "odom:=/robot/odom", "--topic", "goal_pose:=/goal")
    assert second == first
    # the replay's output: inputs as recorded and one plan per cycle, in both readers
    with AnyReader([tmp_path / "a.mcap"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    with AnyReader([BAG]) as reader:
        recorded = {c.topic: c.msgcount for c in reader.connections}
    assert counts["dcc_planner/joint_trajectory"] == PLANS and counts["dcc_planner/contact_forces"] == PLANS
    assert 0 < counts["joint_states"] <= recorded["joint_states"]
    with open(tmp_path / "a.mcap", "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == sum(counts.values())


def test_replay_names_a_missing_topic(tmp_path):
    r = subprocess.run([sys.executable, "-m", "dcc_planner_ros.apps.cli", "replay", str(BAG), "--out",
                        str(tmp_path / "x.mcap"), "--topic", "odom:=/nope"], capture_output=True, text=True)
    assert r.returncode == 2 and "/nope" in r.stderr and len(r.stderr.strip().splitlines()) == 1
