"""The MCAP log: rosbag2-compatible files read back by rosbags and the indexed mcap reader; a killed
writer's file recovered with at most the last second lost; the walk's log."""

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from dcc_planner_ros.ros.mcap_log import McapLog

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def _read_rosbags(path: Path) -> dict:
    out = {}
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        for c, t, raw in reader.messages():
            out.setdefault(c.topic, []).append((t, reader.deserialize(raw, c.msgtype)))
    return out


def _read_mcap_indexed(path: Path) -> dict:
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "an indexed file"
        for _, channel, msg in reader.iter_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append(msg)
    return out


def test_every_message_type_round_trips_through_both_readers(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    path = tmp_path / "log.mcap"
    with McapLog(path) as log:
        log.add_topic("joint_states", "sensor_msgs/msg/JointState", "sensor_data")
        log.add_topic("odom", "nav_msgs/msg/Odometry", "sensor_data")
        log.add_topic("goal_pose", "geometry_msgs/msg/PoseStamped")
        log.add_topic("dcc_planner/status", "diagnostic_msgs/msg/DiagnosticArray")
        for i in range(50):
            js = JointState(name=["a", "b"], position=[float(i), 2.0], velocity=[0.5, -0.5])
            js.header.stamp.sec = i
            log.write("joint_states", js, 1_000_000_000 + i * 10_000_000)
            od = Odometry(child_frame_id="root_link")
            od.header.frame_id = "world"
            od.pose.pose.position.x = 0.01 * i
            log.write("odom", od, 1_000_000_000 + i * 10_000_000)
        log.write("goal_pose", PoseStamped(), 2_000_000_000)
        log.write("dcc_planner/status", DiagnosticArray(status=[DiagnosticStatus(
            level=DiagnosticStatus.WARN, name="planner", values=[KeyValue(key="k", value="v")])]), 2_000_000_000)
    assert not log.errors
    a, b = _read_rosbags(path), _read_mcap_indexed(path)
    counts = {k: len(v) for k, v in a.items()}
    assert counts == {k: len(v) for k, v in b.items()} == {"joint_states": 50, "odom": 50, "goal_pose": 1,
                                                             "dcc_planner/status": 1}
    assert [m.position[0] for _, m in a["joint_states"]] == [float(i) for i in range(50)]
    assert a["odom"][7][1].pose.pose.position.x == 0.07 and a["odom"][0][1].child_frame_id == "root_link"
    assert a["dcc_planner/status"][0][1].status[0].level == 1
    assert [m.log_time for m in b["joint_states"]] == [t for t, _ in a["joint_states"]]
    with open(path, "rb") as f:
        r = make_reader(f)
        meta = {m.name: m.metadata for m in r.iter_metadata()}
        header = r.get_header()
        schemas = {s.name: s for s in r.get_summary().schemas.values()}
    assert header.profile == "ros2"
    assert schemas["nav_msgs/msg/Odometry"].encoding == "ros2msg"
    assert b"MSG: geometry_msgs/PoseWithCovariance" in schemas["nav_msgs/msg/Odometry"].data
    info = __import__("yaml").safe_load(meta["rosbag2"]["serialized_metadata"])
    assert info["message_count"] == 102 and info["storage_identifier"] == "mcap"


WRITER = textwrap.dedent("""
    import sys, time
    from sensor_msgs.msg import JointState
    from dcc_planner_ros.ros.mcap_log import McapLog
    log = McapLog(sys.argv[1])
    log.add_topic("joint_states", "sensor_msgs/msg/JointState", "sensor_data")
    i = 0
    print("started", flush=True)
    while True:
        now = time.time_ns()
        log.write("joint_states", JointState(name=["a"], position=[float(i)]), now)
        i += 1
        time.sleep(0.005)
""")


def test_a_killed_writer_loses_at_most_the_last_second_and_its_file_is_recovered(tmp_path):
    path, fixed = tmp_path / "killed.mcap", tmp_path / "recovered.mcap"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "started"
    time.sleep(3.0)
    killed_at = time.time_ns()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    out = subprocess.run([sys.executable, "-m", "dcc_planner_ros.apps.cli", "recover", str(path), "--out", str(fixed)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    msgs = _read_mcap_indexed(fixed)["joint_states"]
    values = [m.data for m in msgs]
    with AnyReader([fixed], default_typestore=TYPESTORE) as reader:
        got = [(t, reader.deserialize(raw, c.msgtype).position[0]) for c, t, raw in reader.messages()]
    assert [v for _, v in got] == [float(i) for i in range(len(got))], "every message kept, in order"
    assert len(values) == len(got)
    last_t = got[-1][0]
    assert killed_at - last_t <= 1_000_000_000, f"{(killed_at - last_t) * 1e-9:.2f} s lost"
    assert len(got) > 200


def test_recover_rejects_a_missing_file_in_one_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "dcc_planner_ros.apps.cli", "recover", str(tmp_path / "none.mcap"),
                          "--out", str(tmp_path / "x.mcap")], capture_output=True, text=True)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1


def test_the_queue_stays_bounded_and_loses_nothing_when_writers_outrun_the_log(tmp_path):
    """Four threads write 4000 JointStates into a log whose queue holds 50: the queue never holds more,
    and every message is in the file, in each writer's order."""
    import threading

    from sensor_msgs.msg import JointState

    path = tmp_path / "full.mcap"
    log = McapLog(path, max_pending=50)
    log.add_topic("joint_states", "sensor_msgs/msg/JointState", "sensor_data")
    most = [0]
    stop = threading.Event()

    def watch():
        while not stop.is_set():
            most[0] = max(most[0], log.pending())
            time.sleep(0.0005)

    def writer(w):
        for i in range(1000):
            msg = JointState(name=[f"w{w}"], position=[float(i)] * 50)
            log.write("joint_states", msg, 1_000_000 * (w * 1000 + i) + 1)

    watcher = threading.Thread(target=watch)
    watcher.start()
    threads = [threading.Thread(target=writer, args=(w,)) for w in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    log.close()
    stop.set()
    watcher.join()
    assert most[0] <= 50
    got = _read_rosbags(path)["joint_states"]
    assert len(got) == 4000
    for w in range(4):
        positions = [m.position[0] for _, m in got if m.name[0] == f"w{w}"]
        assert positions == [float(i) for i in range(1000)]
