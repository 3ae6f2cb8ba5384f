"""A rosbag2-compatible MCAP log, written by its own thread (README, "Logs, replay, recovery").

The file is what ``ros2 bag record -s mcap`` writes in Jazzy: profile ``ros2``,
one schema per message type with its full ``ros2msg`` definition (dependencies
included, from rosbags' Jazzy type store), one channel per topic whose metadata
holds the offered QoS profiles and the RIHS01 type hash, CDR messages, and the
``rosbag2`` metadata record with the bag's serialized metadata. So a plain
``.mcap`` opens in rosbags, in the mcap readers and in Foxglove.

Callers hand messages to :meth:`McapLog.write` (an rclpy message object or
CDR bytes); serialisation, compression and disk writes happen on the log's
thread, so a slow disk never delays a planning cycle. The thread finishes a
chunk and flushes the file at least every ``flush_period_s`` (0.5 s), so a
process killed with SIGKILL loses at most that much: ``recover`` rebuilds an
indexed file from what is there.
"""

from __future__ import annotations

import queue
import struct
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

ROS_DISTRO = "jazzy"
BAG_VERSION = 9                      # rosbag2's metadata version in Jazzy
_INF = {"sec": 2147483647, "nsec": 4294967295}   # rmw's "infinite" duration, as rosbag2 stores it


def qos_profile(kind: str, depth: int = 10) -> dict:
    """An offered QoS profile as rosbag2 (metadata v9) stores it: ``sensor_data`` or ``reliable``."""
    best_effort = kind == "sensor_data"
    return {"history": "keep_last", "depth": 5 if best_effort else depth,
            "reliability": "best_effort" if best_effort else "reliable", "durability": "volatile",
            "deadline": _INF, "lifespan": _INF, "liveliness": "automatic",
            "liveliness_lease_duration": _INF, "avoid_ros_namespace_conventions": False}


def type_name(msg) -> str:
    """'sensor_msgs/msg/JointState' of an rclpy message object."""
    module = type(msg).__module__.split(".")
    return f"{module[0]}/{module[1]}/{type(msg).__name__}"


_TYPESTORE = None


def typestore():
    """rosbags' Jazzy type store: message definitions and RIHS01 hashes of the standard messages."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def message_definition(msgtype: str) -> tuple[str, str]:
    """(full ros2msg definition with its dependencies, RIHS01 type hash) of a message type."""
    ts = typestore()
    text, _ = ts.generate_msgdef(msgtype, ros_version=2)
    return text, ts.hash_rihs01(msgtype)


@dataclass
class _Topic:
    channel_id: int
    msgtype: str
    qos: str
    type_hash: str
    count: int = 0


def bag_metadata(topics: dict[str, _Topic], start_ns: int, end_ns: int, file_name: str) -> str:
    """The YAML of rosbag2's BagMetadata for the ``rosbag2`` metadata record."""
    count = sum(t.count for t in topics.values())
    duration = max(0, end_ns - start_ns) if count else 0
    start = start_ns if count else 0
    info = {
        "version": BAG_VERSION, "storage_identifier": "mcap", "relative_file_paths": [file_name],
        "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": name, "type": t.msgtype, "serialization_format": "cdr",
                                "offered_qos_profiles": [qos_profile(t.qos)],
                                "type_description_hash": t.type_hash},
             "message_count": t.count} for name, t in topics.items()],
        "compression_format": "", "compression_mode": "",
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": {}, "ros_distro": ROS_DISTRO,
    }
    return yaml.safe_dump(info, sort_keys=False).strip()


_NUMPY = {"double": "float64", "float": "float32", "int8": "int8", "uint8": "uint8", "octet": "uint8",
          "char": "uint8", "int16": "int16", "uint16": "uint16", "int32": "int32", "uint32": "uint32",
          "int64": "int64", "uint64": "uint64", "boolean": "bool"}


def _element_type(ftype: str) -> str | None:
    """The element type of an array or sequence field type, None for a scalar field."""
    if ftype.startswith("sequence<"):
        return ftype[len("sequence<"):].rstrip(">").split(",")[0].strip()
    if ftype.endswith("]"):
        return ftype[:ftype.index("[")]
    return None


def to_rosbags(msg):
    """An rclpy message object as the rosbags type store's message of the same type."""
    import numpy as np
    cls = typestore().types[type_name(msg)]
    values = {}
    for name, ftype in msg.get_fields_and_field_types().items():
        v = getattr(msg, name)
        elem = _element_type(ftype)
        if elem is None:
            if hasattr(v, "get_fields_and_field_types"):
                v = to_rosbags(v)
            elif isinstance(v, bytes) and len(v) == 1:      # rclpy's `byte` fields are bytes
                v = v[0]
            values[name] = v
        elif elem in _NUMPY:
            values[name] = np.asarray(v, dtype=_NUMPY[elem])
        elif elem.startswith("string") or elem.startswith("wstring"):
            values[name] = list(v)
        else:
            values[name] = [to_rosbags(x) for x in v]
    return cls(**values)


def serialize(msg) -> bytes:
    """CDR bytes of an rclpy message, by rosbags' serializer.

    rclpy's own ``serialize_message`` (Fast CDR 2 here) ends some messages (a JointState
    with an empty float64 sequence last) with alignment padding that rosbags, strict on
    message size, rejects; rosbags' serializer writes the exact size, which rclpy reads back.
    """
    if isinstance(msg, (bytes, bytearray, memoryview)):
        return bytes(msg)
    return bytes(typestore().serialize_cdr(to_rosbags(msg), type_name(msg)))


class McapLog:
    """Every message handed to it, in a rosbag2 MCAP file, written off the caller's thread.

    ``write`` only queues. The queue holds at most ``max_pending`` messages: past that, ``write``
    waits for the log's thread rather than grow without bound or drop a message (the node's
    callbacks then take fewer messages, and DDS's bounded queues drop the rest, unlogged because
    untaken). ``close`` (also on ``with`` exit) drains the queue and finishes the file: the summary,
    the indexes and the ``rosbag2`` metadata record.
    """

    def __init__(self, path: str | Path, flush_period_s: float = 0.5, chunk_size: int = 1 << 20,
                 compression: str = "zstd", max_pending: int = 10_000):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.flush_period_s = flush_period_s
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, chunk_size=chunk_size,
                              compression=CompressionType.ZSTD if compression == "zstd" else CompressionType.NONE)
        self._writer.start(profile="ros2", library="dcc_planner_ros")
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._queue: queue.Queue = queue.Queue(maxsize=max_pending)
        self._start_ns: int | None = None
        self._end_ns = 0
        self._lock = threading.Lock()
        self._closed = False
        self.errors: list[str] = []
        self._thread = threading.Thread(target=self._run, name="mcap-log", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ caller side
    def add_topic(self, topic: str, msgtype: str, qos: str = "reliable") -> None:
        """Declare a topic (its type 'pkg/msg/Type' and QoS 'reliable' or 'sensor_data')."""
        self._queue.put(("topic", topic, msgtype, qos))

    def write(self, topic: str, msg, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Queue one message (rclpy object or CDR bytes) of a declared topic."""
        if self._closed:
            return
        self._queue.put(("msg", topic, msg, int(log_time_ns),
                         int(log_time_ns if publish_time_ns is None else publish_time_ns)))

    def pending(self) -> int:
        """Messages queued, not yet written."""
        return self._queue.qsize()

    def close(self) -> None:
        """Write what is queued and finish the file (idempotent)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._queue.put(("stop",))
        self._thread.join()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------ the log's thread
    def _register(self, topic: str, msgtype: str, qos: str) -> None:
        if topic in self._topics:
            return
        text, type_hash = message_definition(msgtype)
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._writer.register_schema(msgtype, "ros2msg", text.encode())
        channel = self._writer.register_channel(
            topic, "cdr", self._schemas[msgtype],
            metadata={"offered_qos_profiles": yaml.safe_dump([qos_profile(qos)], sort_keys=False),
                      "topic_type_hash": type_hash})
        self._topics[topic] = _Topic(channel, msgtype, qos, type_hash)

    def _write(self, topic: str, msg, log_ns: int, pub_ns: int) -> None:
        t = self._topics.get(topic)
        if t is None:
            if isinstance(msg, (bytes, bytearray, memoryview)):
                self.errors.append(f"message on undeclared topic {topic}")
                return
            self._register(topic, type_name(msg), "reliable")
            t = self._topics[topic]
        self._writer.add_message(t.channel_id, log_time=log_ns, data=serialize(msg), publish_time=pub_ns,
                                 sequence=t.count)
        t.count += 1
        self._start_ns = log_ns if self._start_ns is None else min(self._start_ns, log_ns)
        self._end_ns = max(self._end_ns, log_ns)

    def _run(self) -> None:
        last_flush = time.monotonic()
        dirty = False
        while True:
            timeout = max(0.0, self.flush_period_s - (time.monotonic() - last_flush))
            try:
                item = self._queue.get(timeout=timeout if dirty else None)
            except queue.Empty:
                item = None
            if item is not None:
                if item[0] == "stop":
                    break
                try:
                    if item[0] == "topic":
                        self._register(*item[1:])
                    else:
                        self._write(*item[1:])
                        dirty = True
                except Exception as e:   # a bad message must not stop the log
                    self.errors.append(f"{item[1]}: {type(e).__name__}: {e}")
            if dirty and time.monotonic() - last_flush >= self.flush_period_s:
                self._writer.flush()     # finish the chunk and flush: a kill loses at most this period
                last_flush, dirty = time.monotonic(), False
        self._writer.add_metadata("rosbag2", {"serialized_metadata": bag_metadata(
            self._topics, self._start_ns or 0, self._end_ns, self.path.name)})
        self._writer.finish()
        self._file.close()

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        return {k: t.count for k, t in self._topics.items()}


def recover(src: str | Path, dst: str | Path) -> dict:
    """Rebuild a finished, indexed MCAP file from one whose writer was killed.

    Reads the records in file order up to the first incomplete one (a killed writer leaves
    a partial chunk or record at the end) and writes every complete schema, channel,
    message and metadata record again, with a fresh summary and indexes. The ``rosbag2``
    metadata record is rebuilt from the messages found. Returns counts per topic.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    src, dst = Path(src), Path(dst)
    schemas, channels, metadata = {}, {}, []
    counts: dict[int, int] = {}
    truncated = False
    with open(src, "rb") as f, open(dst, "wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="dcc_planner_ros recover")
        schema_ids, channel_ids = {}, {}
        t0, t1 = None, 0
        try:
            for rec in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                if isinstance(rec, Schema):
                    if rec.id not in schema_ids:
                        schemas[rec.id] = rec
                        schema_ids[rec.id] = writer.register_schema(rec.name, rec.encoding, rec.data)
                elif isinstance(rec, Channel):
                    if rec.id not in channel_ids:
                        channels[rec.id] = rec
                        channel_ids[rec.id] = writer.register_channel(rec.topic, rec.message_encoding,
                                                                      schema_ids.get(rec.schema_id, 0),
                                                                      dict(rec.metadata))
                elif isinstance(rec, Message) and rec.channel_id in channel_ids:
                    writer.add_message(channel_ids[rec.channel_id], rec.log_time, rec.data, rec.publish_time,
                                       rec.sequence)
                    counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
                    t0 = rec.log_time if t0 is None else min(t0, rec.log_time)
                    t1 = max(t1, rec.log_time)
                elif isinstance(rec, Metadata) and rec.name != "rosbag2":
                    metadata.append(rec)
        except (McapError, EOFError, ValueError, struct.error):  # the incomplete tail
            truncated = True
        for rec in metadata:
            writer.add_metadata(rec.name, dict(rec.metadata))
        topics = {}
        for cid, ch in channels.items():
            meta = dict(ch.metadata)
            qos = "sensor_data" if "best_effort" in meta.get("offered_qos_profiles", "") else "reliable"
            topics[ch.topic] = _Topic(channel_ids[cid], schemas[ch.schema_id].name if ch.schema_id in schemas else "",
                                      qos, meta.get("topic_type_hash", ""), counts.get(cid, 0))
        writer.add_metadata("rosbag2", {"serialized_metadata": bag_metadata(topics, t0 or 0, t1, dst.name)})
        writer.finish()
    return {"messages": {t: v.count for t, v in topics.items()}, "truncated": truncated}
