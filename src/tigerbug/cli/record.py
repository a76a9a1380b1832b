"""`tigerbug record`: the graph's topics to a rosbag2 bag (mcap or sqlite3), without rosbag2.

The bag is written with the `rosbags` library in the rosbag2 format `ros2 bag info/play` reads
(metadata version 9), every connection with its message definition and RIHS01 type hash embedded,
also for tigerbug_msgs/msg/GaitState: types the rosbags store does not know are registered from the
installed ``share/<pkg>/msg/<Type>.msg`` files (found through the ament index, like rosidl does).

Messages arrive already serialised (CDR, rclpy raw subscriptions: what `ros2 bag record` does too;
no deserialise/serialise round trip) and are written as they come, stamped with their receive time.
Ctrl-C (or SIGTERM) stops the subscriptions, takes what DDS has already delivered, then closes the
bag (metadata.yaml), so nothing received is lost. Crash-safe: the bag is written in files of
``split_s`` (1 s) seconds, each completed and listed in metadata.yaml as it closes
(``tigerbug.cli.segments``), so a SIGKILLed recorder loses at most the last second and the bag
reads as any other (rosbags, ros2 bag, tigerbug report).

Type-store helpers are ROS-free (``typestore_for``); the recorder imports rclpy when it runs.
"""
from __future__ import annotations

import functools
import importlib
import os
import signal
import sys
import time
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from ..ros.ament import ExecutableNotFound, share_directory

# Every topic of the graph (docs/interface.md) with its type (relative names: they live in the recorder's namespace).
DEFAULT_TOPICS: dict[str, str] = {
    'cmd_vel': 'geometry_msgs/msg/Twist',
    'body_pose_cmd': 'geometry_msgs/msg/Pose',
    'imu': 'sensor_msgs/msg/Imu',
    'body_pose': 'geometry_msgs/msg/PoseStamped',
    'joint_targets': 'sensor_msgs/msg/JointState',
    'joint_states': 'sensor_msgs/msg/JointState',
    'gait_state': 'tigerbug_msgs/msg/GaitState',
    'odom': 'nav_msgs/msg/Odometry',
    'ground_truth/odom': 'nav_msgs/msg/Odometry',
    'diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}

STORAGES = ('mcap', 'sqlite3')


# ---- message definitions (ROS-free) -------------------------------------------------------------
def find_msg_file(msgtype: str, ament_prefix_path: str | None = None) -> Path | None:
    """``share/<pkg>/msg/<Type>.msg`` of an installed interface package, or None."""
    pkg, _, name = msgtype.partition('/msg/')
    if not name:
        return None
    try:
        path = share_directory(pkg, ament_prefix_path) / 'msg' / f'{name}.msg'
    except ExecutableNotFound:
        return None
    return path if path.is_file() else None


def _referenced_types(fielddef) -> Iterable[str]:
    """The message type names a rosbags field description refers to."""
    from rosbags.typesys.base import Nodetype
    kind, detail = fielddef
    if kind == Nodetype.NAME:
        yield detail
    elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        yield from _referenced_types(detail[0])


def typestore_for(msgtypes: Iterable[str], ament_prefix_path: str | None = None,
                  msg_files: Mapping[str, Path] | None = None):
    """A rosbags Typestore (ROS 2 Jazzy) that knows every type in ``msgtypes``.

    Types missing from the store are parsed from their installed .msg file (``msg_files`` first:
    ``{'tigerbug_msgs/msg/GaitState': Path(...)}``), with the types they use, recursively.
    Raises LookupError naming a type it cannot find."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    todo = list(msgtypes)
    while todo:
        msgtype = todo.pop()
        if msgtype in store.fielddefs:
            continue
        path = (msg_files or {}).get(msgtype) or find_msg_file(msgtype, ament_prefix_path)
        if path is None:
            raise LookupError(f'no message definition for {msgtype}: is its package installed and sourced?')
        types = get_types_from_msg(Path(path).read_text(), msgtype)
        missing = [ref for _, fields in types.values() for _, fd in fields for ref in _referenced_types(fd)
                   if ref not in store.fielddefs and ref not in types]
        if missing:
            todo += [msgtype, *missing]        # dependencies first, then this one again
            continue
        store.register(types)
    return store


def message_class(msgtype: str):
    """The rclpy message class of ``pkg/msg/Type``."""
    pkg, _, name = msgtype.partition('/msg/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def parse_topics(topics: Sequence[str]) -> dict[str, str | None]:
    """``NAME`` or ``NAME:pkg/msg/Type`` -> {name: type or None (known default or discovered)}."""
    if not topics:
        return dict(DEFAULT_TOPICS)
    out: dict[str, str | None] = {}
    for text in topics:
        name, sep, msgtype = text.partition(':')
        if sep and '/msg/' not in msgtype:
            raise ValueError(f'{text!r}: the type must be pkg/msg/Type')
        out[name] = msgtype if sep else DEFAULT_TOPICS.get(name.lstrip('/'))
    return out


def _qos_time(duration) -> 'object':
    from rosbags.interfaces import QosTime
    ns = duration.nanoseconds
    if ns >= 2147483647 * 10**9:          # infinite, as rosbag2 writes it
        return QosTime(2147483647, 4294967295)
    return QosTime(*divmod(ns, 10**9))


def _bag_qos(profile):
    """rclpy QoSProfile -> rosbags Qos (what the publisher offered; `ros2 bag play` reuses it)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
    return Qos(history=QosHistory(int(profile.history)), depth=int(profile.depth),
               reliability=QosReliability(int(profile.reliability)),
               durability=QosDurability(int(profile.durability)),
               deadline=_qos_time(profile.deadline), lifespan=_qos_time(profile.lifespan),
               liveliness=QosLiveliness(int(profile.liveliness)),
               liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


# ---- the recorder (rclpy) -----------------------------------------------------------------------
class Recorder:
    """Subscribe (raw CDR) to ``topics`` and write every message to a new bag at ``path``."""

    def __init__(self, path: str | Path, topics: Mapping[str, str | None] | None = None,
                 storage: str = 'mcap', namespace: str | None = None, context=None,
                 node_name: str = 'tigerbug_recorder', split_s: float = 1.0):
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from .segments import SegmentedWriter
        if storage not in STORAGES:
            raise ValueError(f'storage must be one of {STORAGES}')
        self._rclpy = rclpy
        self._QoSProfile, self._Reliability = QoSProfile, ReliabilityPolicy
        self.topics = dict(DEFAULT_TOPICS if topics is None else topics)
        known = [t for t in self.topics.values() if t]
        self.typestore = typestore_for(known)
        self.writer = SegmentedWriter(Path(path), storage=storage, split_s=split_s, version=9)
        self.writer.open()
        kw = {'namespace': namespace} if namespace else {}
        self.node = rclpy.create_node(node_name, context=context, **kw)
        self.subs: dict[str, object] = {}            # topic name -> subscription
        self.types: dict[str, str] = {}              # topic name -> type subscribed with
        self.best_effort: set[str] = set()
        self.connections: dict[tuple[str, str], object] = {}
        self.counts: dict[str, int] = {}
        self.received = 0
        self.closed = False
        self.started = time.monotonic()
        self.silent_warned: set[str] = set()         # topics said to have no publisher
        self.silent_after = 5.0                      # s of discovery before saying so (a loaded
                                                     # machine can take 2-3 s to discover a publisher)
        for name, msgtype in self.topics.items():
            if msgtype:
                self._subscribe(name, msgtype)
        self._timer = self.node.create_timer(0.5, self._discover)
        self._flush_timer = self.node.create_timer(0.25, self.writer.flush)   # quiet topics too

    def _resolved(self, name: str) -> str:
        return self.node.resolve_topic_name(name)

    def _subscribe(self, name: str, msgtype: str, best_effort: bool = False) -> None:
        old = self.subs.pop(name, None)
        if old is not None:
            self.node.destroy_subscription(old)
        qos = self._QoSProfile(depth=1000, reliability=self._Reliability.BEST_EFFORT if best_effort
                               else self._Reliability.RELIABLE)
        topic = self._resolved(name)
        self.subs[name] = self.node.create_subscription(
            message_class(msgtype), name, functools.partial(self._on_message, topic, msgtype), qos, raw=True)
        self.types[name] = msgtype
        if best_effort:
            self.best_effort.add(name)

    def _discover(self) -> None:
        """Subscribe to topics whose type only discovery tells; match best-effort publishers;
        say which topics nobody publishes (after ``silent_after`` s of discovery), and when one that was
        said to be silent gets a publisher."""
        graph = dict(self.node.get_topic_names_and_types())
        for name in self.topics:
            topic = self._resolved(name)
            published = self.counts.get(topic, 0) > 0 or self.node.count_publishers(topic) > 0
            if topic in self.silent_warned and published:
                self.silent_warned.discard(topic)
                self.node.get_logger().info(f'{topic} has a publisher now')
            elif (topic not in self.silent_warned and not published
                  and time.monotonic() - self.started >= self.silent_after):
                self.silent_warned.add(topic)
                self.node.get_logger().warn(f'nobody publishes {topic} (yet): nothing to record there '
                                            '(a typo, another namespace, or the node is not running?)')
        for name, _wanted in self.topics.items():
            topic = self._resolved(name)
            types = [t for t in graph.get(topic, []) if '/msg/' in t]
            if name not in self.subs:
                if len(types) == 1:
                    try:
                        self.typestore = typestore_for([*self.types.values(), types[0]])
                        self._subscribe(name, types[0])
                        self.node.get_logger().info(f'recording {topic} ({types[0]})')
                    except (LookupError, ImportError, AttributeError) as exc:
                        self.node.get_logger().warn(f'cannot record {topic}: {exc}', throttle_duration_sec=10.0)
                continue
            if name in self.best_effort:
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if any(i.qos_profile.reliability == self._Reliability.BEST_EFFORT for i in infos):
                self._subscribe(name, self.types[name], best_effort=True)   # reliable would not match

    def _connection(self, topic: str, msgtype: str):
        key = (topic, msgtype)
        conn = self.connections.get(key)
        if conn is None:
            offered = []
            try:
                offered = [_bag_qos(i.qos_profile) for i in self.node.get_publishers_info_by_topic(topic)
                           if i.topic_type == msgtype]
            except Exception:  # noqa: BLE001 - the QoS is informative only
                offered = []
            conn = self.writer.add_connection(topic, msgtype, typestore=self.typestore,
                                              offered_qos_profiles=offered[:1])
            self.connections[key] = conn
        return conn

    def _on_message(self, topic: str, msgtype: str, data: bytes) -> None:
        if self.closed:
            return
        self.writer.write(self._connection(topic, msgtype), time.time_ns(), data)
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self.received += 1

    def close(self, executor=None, drain: float = 0.3) -> None:
        """Take what DDS already delivered (until ``drain`` s pass without a message), close the bag."""
        if self.closed:
            return
        if executor is not None:
            deadline = time.monotonic() + 3.0
            last, quiet_since = self.received, time.monotonic()
            while time.monotonic() < deadline and time.monotonic() - quiet_since < drain:
                executor.spin_once(timeout_sec=0.02)
                if self.received != last:
                    last, quiet_since = self.received, time.monotonic()
        self.closed = True
        self.node.destroy_timer(self._timer)
        self.node.destroy_timer(self._flush_timer)
        for sub in self.subs.values():
            self.node.destroy_subscription(sub)
        self.subs.clear()
        self.writer.close()
        self.node.destroy_node()


def main(bag: str, topics: Sequence[str] = (), storage: str = 'mcap', namespace: str | None = None,
         duration: float | None = None, ros_args: Sequence[str] = ()) -> int:
    """`tigerbug record DIR [topics...]`: record until Ctrl-C / SIGTERM (or ``duration`` s)."""
    if os.path.exists(bag):
        print(f'tigerbug record: {bag} exists already; a bag needs a new directory', file=sys.stderr)
        return 1
    try:
        wanted = parse_topics(topics)
        typestore_for([t for t in wanted.values() if t])      # fail early on an unknown type
    except (ValueError, LookupError) as exc:
        print(f'tigerbug record: {exc}', file=sys.stderr)
        return 1
    parent = os.path.dirname(os.path.abspath(bag))
    if not os.path.isdir(parent) or not os.access(parent, os.W_OK | os.X_OK):
        why = 'does not exist' if not os.path.isdir(parent) else 'is not writable'
        print(f'tigerbug record: cannot create the bag {bag}: {parent} {why}', file=sys.stderr)
        return 1
    stop = {'why': None}

    def on_signal(signum, _frame):
        stop['why'] = signal.Signals(signum).name
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, on_signal)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})    # blocked by `tigerbug up`
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from .segments import BagError
    rclpy.init(args=['tigerbug_record', *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    try:
        recorder = Recorder(bag, wanted, storage=storage, namespace=namespace)
    except BagError as exc:
        print(f'tigerbug record: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    executor = SingleThreadedExecutor()
    executor.add_node(recorder.node)
    resolved = [recorder._resolved(n) for n in wanted]
    names = ', '.join(resolved)
    print(f'recording {names} to {bag} ({storage}); Ctrl-C to stop', flush=True)
    end = time.monotonic() + duration if duration else None
    try:
        while stop['why'] is None and (end is None or time.monotonic() < end):
            executor.spin_once(timeout_sec=0.1)
    finally:
        recorder.close(executor)
        executor.shutdown()
        rclpy.try_shutdown()
        # closed: a supervisor's repeated SIGINT must not kill the interpreter while it exits
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_IGN)
    counts = ', '.join(f'{t} {n}' for t, n in sorted(recorder.counts.items())) or 'no messages'
    print(f'{stop["why"] or "done"}: wrote {recorder.received} messages to {bag}: {counts}', flush=True)
    empty = [t for t in resolved if t not in recorder.counts]
    if recorder.received == 0:
        print(f'tigerbug record: wrote no message: nobody published on {", ".join(empty)} while it ran '
              f'(namespace {namespace or "/"})', file=sys.stderr, flush=True)
        return 1
    if empty:
        print(f'tigerbug record: warning: no message on {", ".join(empty)}', file=sys.stderr, flush=True)
    return 0
