"""Two or three hosts on one machine: Linux network namespaces on a small bridged subnet.

Test and bench support (not part of the robot's software). Each *host* is a network namespace
with its loopback up and one interface, ``eth0``, a veth pair whose other end is a port of a
bridge; the bridge (the "switch") lives in a namespace of its own, so nothing of the network
touches the machine's own (root) namespace and no packet can leave it::

    host robot (10.X.Y.1/24) eth0 ==veth== port-robot ┐
                                                     ├ br0  (namespace <tag>-switch)
    host operator (10.X.Y.2/24) eth0 ==veth== port-operator ┘

``eth0`` has multicast on and a route for 224.0.0.0/4, so DDS discovers across the bridge by
multicast (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``); ``Host.env(static_peers=True)`` gives the
alternative without multicast (``LOCALHOST`` plus ``ROS_STATIC_PEERS`` naming the other hosts).
``Network.link_down(host)`` takes the host's switch port down (the cable pulled at the switch:
``eth0`` loses its carrier and keeps its address and routes), ``link_up`` puts it back.

Unique per run: namespace names carry the pid and a counter (``tbnet-<pid>-<n>-<host>``), the
subnet is derived from the leased ROS_DOMAIN_ID (else the pid), so two copies of the test suite
in parallel never meet. The namespaces are deleted by ``close()`` (also on an exception in a
``with`` block and at interpreter exit); namespaces left by a run that was killed (its pid is
gone) are deleted when the next Network starts.

Processes run inside a host with ``ip netns exec`` (``Host.start``). A probe node (subscribe,
publish at a rate, call a service, look at the graph) runs on a host in a process of its own
(``Host.probe`` -> RemoteProbe, driven from the test over a pipe): Fast DDS fixes a process's host
identity (its GUID prefix) with the first participant, so two participants of one process in two
namespaces would take each other for the same host and never meet. One process per probe is also
what a second computer is.

Needs root or CAP_NET_ADMIN and the ``ip`` command (iproute2); ``unavailable_reason()`` says why
not where they are missing. No traffic control (netem) is used.
"""
from __future__ import annotations

import atexit
import ctypes
import importlib
import itertools
import multiprocessing
import os
import re
import shutil
import subprocess
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

PREFIX = 'tbnet'
NETNS_DIR = Path('/run/netns')
CLONE_NEWNET = 0x40000000
_counter = itertools.count()


class NetnsError(RuntimeError):
    """An `ip` command of the harness failed."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    out = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=20)
    if check and out.returncode != 0:
        raise NetnsError(f"ip {' '.join(args)}: {out.stderr.strip() or out.stdout.strip()}")
    return out


def unavailable_reason() -> str | None:
    """None if network namespaces can be made here, else why not (for a pytest skip)."""
    if shutil.which('ip') is None:
        return 'the ip command (iproute2) is not installed'
    probe = f'{PREFIX}-probe-{os.getpid()}'
    out = _ip('netns', 'add', probe, check=False)
    if out.returncode != 0:
        return (f'network namespaces are not permitted here (needs root or CAP_NET_ADMIN): '
                f'ip netns add: {out.stderr.strip()}')
    try:
        out = _ip('-n', probe, 'link', 'add', 'v0', 'type', 'veth', 'peer', 'name', 'v1', check=False)
        if out.returncode != 0:
            return f'veth pairs cannot be made here: {out.stderr.strip()}'
    finally:
        _ip('netns', 'delete', probe, check=False)
    return None


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale() -> list[str]:
    """Delete the namespaces of harness runs whose process is gone; returns their names."""
    removed = []
    if not NETNS_DIR.is_dir():
        return removed
    rx = re.compile(rf'^{PREFIX}-(?:probe-)?(\d+)(?:-|$)')
    for entry in NETNS_DIR.iterdir():
        m = rx.match(entry.name)
        if m and not _pid_alive(int(m.group(1))):
            if _ip('netns', 'delete', entry.name, check=False).returncode == 0:
                removed.append(entry.name)
    return removed


def _setns(netns: str) -> None:
    """Move the calling thread into the network namespace ``netns``."""
    libc = ctypes.CDLL(None, use_errno=True)
    fd = os.open(NETNS_DIR / netns, os.O_RDONLY)
    try:
        if libc.setns(fd, CLONE_NEWNET) != 0:
            err = ctypes.get_errno()
            raise OSError(err, f'setns({netns}): {os.strerror(err)}')
    finally:
        os.close(fd)


@dataclass
class Host:
    """One host of a Network: a network namespace with ``eth0`` at ``address``."""
    name: str
    netns: str
    address: str
    network: 'Network' = field(repr=False)

    def command(self, argv: Sequence[str]) -> list[str]:
        """``argv`` run inside this host (``ip netns exec``: the same process, exec'd)."""
        return ['ip', 'netns', 'exec', self.netns, *argv]

    def env(self, base: Mapping[str, str] | None = None, *, static_peers: bool = False,
            discovery: str | None = None, peers: Sequence[str] | None = None) -> dict:
        """The environment of a ROS process on this host: the network's ROS_DOMAIN_ID and

        - by default ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (multicast over the bridge);
        - ``static_peers=True``: ``LOCALHOST`` and ``ROS_STATIC_PEERS`` = the other hosts;
        - ``discovery`` / ``peers`` set the two variables as given (``peers=[]`` removes
          ROS_STATIC_PEERS)."""
        env = dict(os.environ if base is None else base)
        env['ROS_DOMAIN_ID'] = str(self.network.domain_id)
        env.pop('ROS_LOCALHOST_ONLY', None)
        env.setdefault('PYTHONUNBUFFERED', '1')
        if static_peers:
            discovery = discovery or 'LOCALHOST'
            peers = [h.address for h in self.network.hosts.values() if h is not self] if peers is None else peers
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery or 'SUBNET'
        if peers:
            env['ROS_STATIC_PEERS'] = ';'.join(peers)
        else:
            env.pop('ROS_STATIC_PEERS', None)
        return env

    def start(self, argv: Sequence[str], env: Mapping[str, str] | None = None, name: str | None = None, **kw):
        """Start ``argv`` inside this host as a tigerbug_testing-style NodeProcess (output
        collected); it is stopped by ``Network.close`` if still running."""
        from . import NodeProcess
        proc = NodeProcess(self.command(argv), env=dict(self.env() if env is None else env),
                           name=name or Path(argv[0]).name, **kw)
        self.network.processes.append(proc)
        return proc

    def run(self, argv: Sequence[str], **kw) -> subprocess.CompletedProcess:
        """Run ``argv`` inside this host to completion (subprocess.run arguments)."""
        return subprocess.run(self.command(argv), **kw)

    def probe(self, name: str = 'probe', env: Mapping[str, str] | None = None) -> 'RemoteProbe':
        """A ROS probe node in a process of its own on this host (see RemoteProbe); the discovery
        variables of ``env`` (default ``self.env()``) apply to it."""
        probe = RemoteProbe(self, name, dict(self.env() if env is None else env))
        self.network.probes.append(probe)
        return probe


class Network:
    """Hosts joined by a bridge, each a network namespace (see the module docstring).

    ``with Network(('robot', 'operator'), domain_id=lease.id) as net: net.hosts['robot']...``"""

    def __init__(self, hosts: Sequence[str] = ('robot', 'operator'), domain_id: int | None = None):
        if not 2 <= len(hosts) <= 8 or len(set(hosts)) != len(hosts):
            raise ValueError(f'2..8 distinct host names, not {hosts!r}')
        for h in hosts:
            if not re.fullmatch(r'[a-z][a-z0-9]{0,9}', h):
                raise ValueError(f'host name {h!r}: lower-case letters and digits, at most 10')
        pid = os.getpid()
        self.tag = f'{PREFIX}-{pid}-{next(_counter)}'
        self.domain_id = domain_id if domain_id is not None else 1 + pid % 100
        # 10.A.B.0/24 from the domain id and the pid: distinct for runs in parallel (the
        # namespaces isolate them anyway; unique subnets keep a leak visible, not confusing).
        a = 100 + (self.domain_id % 100)
        b = (pid + int(self.tag.rsplit('-', 1)[1])) % 256
        self.subnet = f'10.{a}.{b}'
        self.switch = f'{self.tag}-switch'
        self.hosts: dict[str, Host] = {
            name: Host(name, f'{self.tag}-{name}', f'{self.subnet}.{i + 1}', self)
            for i, name in enumerate(hosts)}
        self.processes: list = []
        self.probes: list = []
        self._made: list[str] = []
        self._closed = False

    # ---- building and tearing down ------------------------------------------------------------
    def start(self) -> 'Network':
        remove_stale()
        atexit.register(self.close)
        try:
            self._add(self.switch)
            _ip('-n', self.switch, 'link', 'add', 'br0', 'type', 'bridge')
            _ip('-n', self.switch, 'link', 'set', 'br0', 'up')
            _ip('-n', self.switch, 'link', 'set', 'lo', 'up')
            for host in self.hosts.values():
                self._add(host.netns)
                port = f'port-{host.name}'
                _ip('-n', self.switch, 'link', 'add', port, 'type', 'veth', 'peer', 'name', 'eth0',
                    'netns', host.netns)
                _ip('-n', self.switch, 'link', 'set', port, 'master', 'br0', 'up')
                _ip('-n', host.netns, 'link', 'set', 'lo', 'up')
                _ip('-n', host.netns, 'addr', 'add', f'{host.address}/24', 'dev', 'eth0')
                _ip('-n', host.netns, 'link', 'set', 'eth0', 'multicast', 'on', 'up')
                _ip('-n', host.netns, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0')
        except BaseException:
            self.close()
            raise
        return self

    def _add(self, netns: str) -> None:
        _ip('netns', 'add', netns)
        self._made.append(netns)

    def close(self) -> None:
        """Stop every process and probe started on the hosts, delete the namespaces."""
        if self._closed:
            return
        self._closed = True
        for probe in self.probes:
            try:
                probe.close()
            except Exception:                  # noqa: BLE001 - tearing down regardless
                pass
        for proc in self.processes:
            try:
                proc.stop(timeout=10)
            except Exception:                  # noqa: BLE001
                pass
        for netns in reversed(self._made):
            _ip('netns', 'delete', netns, check=False)
        self._made.clear()
        atexit.unregister(self.close)

    def __enter__(self) -> 'Network':
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- faults -----------------------------------------------------------------------------
    def link_down(self, host: str) -> None:
        """Pull ``host``'s cable at the switch: its switch port goes down, eth0 loses carrier."""
        _ip('-n', self.switch, 'link', 'set', f'port-{self.hosts[host].name}', 'down')

    def link_up(self, host: str) -> None:
        _ip('-n', self.switch, 'link', 'set', f'port-{self.hosts[host].name}', 'up')

    def namespaces(self) -> list[str]:
        return list(self._made)


# ---- probe processes --------------------------------------------------------------------------
def _resolve(type_name: str):
    """'geometry_msgs/msg/Twist' -> the class."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class _ProbeNode:
    """Runs in the probe process: an rclpy node spun by a thread; every call from the pipe."""

    def __init__(self, domain_id: int, name: str):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self._rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.received: dict[str, list] = {}
        self.published: dict[str, list] = {}
        self.pubs: dict[str, object] = {}
        self.timers: dict[str, object] = {}
        self.repeat_msg: dict[str, object] = {}
        self._stop = threading.Event()
        self._spinner = threading.Thread(target=self._spin, daemon=True)
        self._spinner.start()

    def _spin(self):
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def subscribe(self, type_name: str, topic: str, depth: int = 10, best_effort: bool = False) -> None:
        """Keep the messages of ``topic``. With a deep queue (``depth=2000``) a probe slowed by a
        loaded machine falls behind but loses nothing; with a shallow one it drops old messages
        and stays current."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        bucket = self.received.setdefault(topic, [])
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                         else ReliabilityPolicy.RELIABLE)

        def keep(msg):
            t = time.time()
            with self.lock:
                bucket.append((t, msg))
        self.node.create_subscription(_resolve(type_name), topic, keep, qos)

    def take(self, topic: str, since: int = 0) -> list:
        with self.lock:
            return list(self.received.get(topic, [])[since:])

    def count(self, topic: str) -> int:
        with self.lock:
            return len(self.received.get(topic, []))

    def last(self, topic: str):
        with self.lock:
            bucket = self.received.get(topic, [])
            return bucket[-1] if bucket else None

    def clear(self, topic: str) -> None:
        with self.lock:
            self.received.get(topic, []).clear()

    def _publisher(self, topic: str, msg):
        if topic not in self.pubs:
            self.pubs[topic] = self.node.create_publisher(type(msg), topic, 10)
            self.published[topic] = []
        return self.pubs[topic]

    def publish(self, topic: str, msg) -> float:
        pub = self._publisher(topic, msg)
        t = time.time()
        pub.publish(msg)
        with self.lock:
            self.published[topic].append((t, msg))
        return t

    def repeat(self, topic: str, msg, rate_hz: float = 20.0, count_in: str | None = None) -> None:
        """Publish ``msg`` on ``topic`` at ``rate_hz`` from now on (a teleop holding a key);
        a later call changes the message; ``msg=None`` stops. ``count_in`` names a float field
        (e.g. 'linear.z' of a Twist) that carries a running count, so each message is told apart."""
        if msg is None:
            timer = self.timers.pop(topic, None)
            if timer is not None:
                self.node.destroy_timer(timer)
            return
        self._publisher(topic, msg)
        self.repeat_msg[topic] = (msg, count_in)
        if topic not in self.timers:
            self.timers[topic] = self.node.create_timer(1.0 / rate_hz, lambda: self._repeat_once(topic))

    def _repeat_once(self, topic: str) -> None:
        msg, count_in = self.repeat_msg[topic]
        if count_in:
            import copy
            msg = copy.deepcopy(msg)
            *path, leaf = count_in.split('.')
            obj = msg
            for name in path:
                obj = getattr(obj, name)
            self.counter = getattr(self, 'counter', 0) + 1
            setattr(obj, leaf, float(self.counter))
        self.publish(topic, msg)

    def sent(self, topic: str, since: int = 0) -> list:
        with self.lock:
            return list(self.published.get(topic, [])[since:])

    def subscription_count(self, topic: str) -> int:
        pub = self.pubs.get(topic)
        return pub.get_subscription_count() if pub is not None else 0

    def count_publishers(self, topic: str) -> int:
        return self.node.count_publishers(topic)

    def topic_names(self) -> list[str]:
        return [t for t, _ in self.node.get_topic_names_and_types()]

    def call(self, type_name: str, service: str, request, timeout: float = 10.0):
        client = self.node.create_client(_resolve(type_name), service)
        try:
            deadline = time.monotonic() + timeout
            while not client.service_is_ready():
                if time.monotonic() > deadline:
                    raise TimeoutError(f'service {service} not available')
                time.sleep(0.02)
            future = client.call_async(request)
            while not future.done():
                if time.monotonic() > deadline:
                    raise TimeoutError(f'service {service} did not answer')
                time.sleep(0.01)
            return future.result()
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        self._stop.set()
        self._spinner.join(5)
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


def _probe_main(conn, netns: str, env: dict, name: str) -> None:     # pragma: no cover - child process
    try:
        _setns(netns)
        for key in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY'):
            os.environ.pop(key, None)
        os.environ.update(env)
        node = _ProbeNode(int(env['ROS_DOMAIN_ID']), name)
    except BaseException:                 # noqa: BLE001 - reported to the parent
        conn.send(('error', traceback.format_exc()))
        return
    conn.send(('ok', None))
    while True:
        try:
            method, args, kwargs = conn.recv()
        except EOFError:
            break
        if method == 'close':
            node.close()
            conn.send(('ok', None))
            break
        try:
            conn.send(('ok', getattr(node, method)(*args, **kwargs)))
        except BaseException as exc:      # noqa: BLE001 - reported to the parent
            conn.send(('raise', (exc, traceback.format_exc())))


class RemoteProbe:
    """A ROS node in a process of its own on a Host, called from here over a pipe.

    Methods: ``subscribe(type, topic)`` (messages kept with their receive time, ``time.time()``),
    ``take(topic, since=0)`` -> [(t, msg), ...], ``last(topic)``, ``count(topic)``, ``clear``;
    ``publish(topic, msg)`` -> send time, ``repeat(topic, msg, rate_hz)`` (``msg=None`` stops),
    ``sent(topic)``; ``subscription_count(topic)`` (of this probe's publisher),
    ``count_publishers(topic)``, ``topic_names()``; ``call(srv_type, service, request)``.
    Types are named like 'geometry_msgs/msg/Twist'; messages travel pickled."""

    def __init__(self, host: Host, name: str, env: dict, timeout: float = 120.0):
        self.host = host
        self.name = name
        ctx = multiprocessing.get_context('spawn')
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_probe_main, args=(child, host.netns, env, name),
                                 name=f'probe-{host.name}-{name}', daemon=True)
        self._proc.start()
        child.close()
        self._lock = threading.Lock()
        self._timeout = timeout
        self._ready = False          # the process starts in the background: probes start in parallel

    def _wait_ready(self) -> None:
        if self._ready:
            return
        if not self._conn.poll(self._timeout):
            self._proc.kill()
            raise NetnsError(f'probe {self.name} on {self.host.name} did not start within {self._timeout} s')
        status, detail = self._conn.recv()
        if status != 'ok':
            raise NetnsError(f'probe {self.name} on {self.host.name} failed to start:\n{detail}')
        self._ready = True

    def _call(self, method: str, *args, **kwargs):
        with self._lock:
            self._wait_ready()
            self._conn.send((method, args, kwargs))
            status, value = self._conn.recv()
        if status == 'raise':
            exc, tb = value
            raise exc.__class__(f'{exc} (in probe {self.name} on {self.host.name}:\n{tb})')
        return value

    def __getattr__(self, method: str):
        if method.startswith('_'):
            raise AttributeError(method)
        return lambda *args, **kwargs: self._call(method, *args, **kwargs)

    def wait_message(self, topic: str, predicate, timeout: float = 30.0, since: int | None = None):
        """The first message of ``topic`` received from index ``since`` on (default: from now)
        for which ``predicate(msg)`` holds, as (t, msg); None after ``timeout`` s. Every message
        is looked at, so a probe lagging behind on a loaded machine is judged on what the robot
        sent, not on how late the probe took it in."""
        index = self.count(topic) if since is None else since
        deadline = time.monotonic() + timeout
        while True:
            new = self.take(topic, index)
            index += len(new)
            for t, msg in new:
                if predicate(msg):
                    return t, msg
            if time.monotonic() > deadline:
                return None
            time.sleep(0.05)

    def wait_for(self, predicate, timeout: float = 10.0, interval: float = 0.05) -> bool:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            time.sleep(interval)
        return True

    def close(self) -> None:
        if self._proc.is_alive():
            try:
                self._call('close')
            except (OSError, EOFError, NetnsError):
                pass
            self._proc.join(10)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join(5)
