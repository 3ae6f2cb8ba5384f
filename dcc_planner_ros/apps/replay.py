"""``dcc-planner replay BAG --out OUT.mcap``: a recorded bag's state and goal through the planner, offline.

Reads a rosbag2 bag (a plain ``.mcap``, or a bag folder with ``metadata.yaml``
and MCAP or sqlite3 storage) with rosbags, converts its messages with the same
msg_conversion functions as the node, and drives the same PlanningCore. It
plans once per ``walk.advance_knots * horizon.dt`` of the bag's time, from the
newest valid state at that time, so the same bag gives the same plans every
time (Ipopt is deterministic). Its solves have no CPU-time budget (``solver.warm_max_cpu_time``,
``solver.max_cpu_time``): a time limit would make a solve that ends near it depend on the machine
and its load (measured: a replay's second plan took 25 s of a 30 s budget, and once gave another
plan); Ipopt's iteration limits bound them. Inputs (as recorded) and outputs go to OUT.mcap.
"""

from __future__ import annotations

from pathlib import Path

from ..core.settings import Settings

STATE_TOPICS = ("joint_states", "odom", "goal_pose")
UNBOUNDED_CPU_TIME = 1e5    # [s], the largest the settings admit: no time limit on a replay's solves


def _rclpy_message(rosbags_msg, cls):
    """A rosbags message as the rclpy message class (field by field, recursively)."""
    import numpy as np
    out = cls()
    for name in cls.get_fields_and_field_types():
        v = getattr(rosbags_msg, name)
        cur = getattr(out, name)
        if hasattr(cur, "get_fields_and_field_types"):
            setattr(out, name, _rclpy_message(v, type(cur)))
        elif isinstance(v, np.ndarray):
            setattr(out, name, v.tolist())
        else:
            setattr(out, name, v)
    return out


def replay(bag: Path, out: Path, settings: Settings, remap: dict[str, str] | None = None, progress=None,
           max_plans: int | None = None) -> dict:
    """Plan through a bag (at most `max_plans` cycles); returns counts and the plans' digest (a hash of every plan)."""
    import hashlib

    import numpy as np
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import JointState

    from msg_conversion.plan import plan_messages
    from msg_conversion.state import InputError, goal_from_pose, joint_state_to_joints, odometry_to_base

    from ..ros.mcap_log import McapLog
    from ..ros.node_topics import declare_topics
    from ..core.planning.planning_core import PlanningCore, sole_placements
    from ..core.planning.references import Goal

    remap = remap or {}
    recorded = {t: remap.get(t, t) for t in STATE_TOPICS}
    classes = {"joint_states": JointState, "odom": Odometry, "goal_pose": PoseStamped}
    settings = settings.replace(**{"solver.warm_max_cpu_time": UNBOUNDED_CPU_TIME,
                                   "solver.max_cpu_time": UNBOUNDED_CPU_TIME})
    core = PlanningCore(settings)
    period_ns = int(round(settings.walk.advance_knots * settings.horizon.dt * 1e9))
    log = McapLog(out)
    declare_topics(log)
    digest = hashlib.sha256()
    joints = base = goal = None
    next_plan_ns = None
    plans, rejected = 0, []
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in recorded.values()]
        missing = [t for t, r in recorded.items() if r not in {c.topic for c in conns}]
        if missing:
            raise ValueError(f"{bag}: no topic {', '.join(recorded[t] for t in missing)} "
                             f"(topics: {', '.join(sorted({c.topic for c in reader.connections}))})")
        by_recorded = {v: k for k, v in recorded.items()}
        total = sum(c.msgcount for c in conns)
        for i, (conn, t_ns, raw) in enumerate(reader.messages(connections=conns)):
            topic = by_recorded[conn.topic]
            log.write(topic, bytes(raw), t_ns)
            msg = _rclpy_message(reader.deserialize(raw, conn.msgtype), classes[topic])
            try:
                if topic == "joint_states":
                    joints = joint_state_to_joints(msg, settings.robot.joints)
                elif topic == "odom":
                    base = odometry_to_base(msg, settings.node.world_frame)
                else:
                    goal = Goal(*goal_from_pose(msg, settings.node.world_frame))
            except InputError as e:
                rejected.append(f"{topic}: {e}")
                continue
            if progress is not None:
                progress(i + 1, total, f"{plans} plans")
            if joints is None or base is None or goal is None:
                continue
            stamp = min(joints.stamp_ns, base.stamp_ns)
            if next_plan_ns is not None and stamp < next_plan_ns:
                continue
            if max_plans is not None and plans >= max_plans:
                break
            result = core.cycle(joints, base, goal, stamp)
            plans += 1
            next_plan_ns = stamp + period_ns
            plan = result.plan
            for name in ("joint_positions", "joint_velocities", "contact_positions", "contact_forces", "com"):
                digest.update(np.ascontiguousarray(getattr(plan, name)).tobytes())
            for out_topic, m in plan_messages(plan, sole_placements(core.problem, plan)).items():
                log.write(out_topic, m, t_ns, plan.stamp_ns)
    log.close()
    return {"plans": plans, "rejected": rejected, "digest": digest.hexdigest(), "out": str(out),
            "messages": log.message_counts}
