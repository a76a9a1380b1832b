"""A process supervisor for the TigerBug node graph (what `tigerbug up` runs instead of a launch file).

Every node is its own process, started exactly as `ros2 run PKG EXE --ros-args ...` starts it
(``<prefix>/lib/PKG/EXE`` from the ament index). The supervisor

- prefixes every output line of a background node with the node's name;
- runs at most one node in the foreground, on the real terminal (the keyboard teleop);
- restarts a node that exits on its own, with back-off (0.5, 1, 2, 4, 8 s), and says so; after
  ``max_restarts`` quick failures in a row it gives up: the node "could not start", the graph is
  shut down and the supervisor's exit status is 1;
- on Ctrl-C / SIGTERM stops the graph in stages (``NodeSpec.stage``, low first: the teleop and the
  controllers before the driver, the driver before the virtual robot whose serial port it writes its
  last commands to, the recorder last): SIGINT to every process of the stage, wait ``grace`` s, then
  SIGTERM, then SIGKILL. Exit status 0 only if every node exited with 0.

ROS-free (only subprocess and signals), so it is tested with small stand-in children.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Iterable, Mapping, Sequence

from ..gait import gait_names
from ..ros.ament import ExecutableNotFound, find_executable

#: the supervisor's pid, in every node's environment: a node whose parent changes stops itself
PARENT_ENV = 'TIGERBUG_PARENT_PID'
RESEND_S = 0.5                          # s between repeated stop SIGINTs to a starting node
BACKOFF = (0.5, 1.0, 2.0, 4.0, 8.0)     # s before restart 1, 2, 3, ... (the last one repeats)
SUPERVISOR = 'tigerbug'                 # the prefix of the supervisor's own lines

_COLOURS = ('36', '33', '32', '35', '34', '31', '96', '93', '92', '95')


@dataclass
class NodeSpec:
    """One process of the graph."""
    name: str                               # shown as the line prefix; the node name for ROS nodes
    command: list[str]                      # argv, executable first
    foreground: bool = False                # on the real terminal (stdin/stdout inherited)
    stage: int = 1                          # shutdown order: lower stages are stopped first
    restart: bool = True                    # restart when it exits on its own
    wait_for_path: str | None = None        # start later nodes only once this path exists
    env: Mapping[str, str] | None = None    # extra environment for this node
    # A TigerBug Python node: it starts with SIGINT ignored and blocked (a Ctrl-C while Python is
    # still starting would be a KeyboardInterrupt traceback; the node's own handler takes over and
    # unblocks it once it runs), and the stop's SIGINT is repeated every RESEND_S until it exits or
    # the grace ends. Not for other programs (a C++ node would never see its SIGINT).
    python_node: bool = False


def format_param(value) -> str:
    """A Python value as the YAML of ``-p name:=value``."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(format_param(v) for v in value) + ']'
    return str(value)


def normalize_namespace(namespace: str | None) -> str | None:
    if not namespace:
        return None
    namespace = '/' + namespace.strip('/')
    return None if namespace == '/' else namespace


def ros_arguments(namespace: str | None = None, params_file: str | None = None,
                  params: Mapping[str, object] | None = None, remaps: Iterable[str] = (),
                  extra: Sequence[str] = ()) -> list[str]:
    """The ``--ros-args`` part of a `ros2 run` command line (empty if nothing to pass)."""
    args: list[str] = []
    ns = normalize_namespace(namespace)
    if ns:
        args += ['-r', f'__ns:={ns}']
    for remap in remaps:
        args += ['-r', remap]
    if params_file:
        args += ['--params-file', str(params_file)]
    for name, value in (params or {}).items():
        args += ['-p', f'{name}:={format_param(value)}']
    args += list(extra)
    return ['--ros-args', *args] if args else []


def ros_node(package: str, executable: str, *, args: Sequence[str] = (), namespace: str | None = None,
             params_file: str | None = None, params: Mapping[str, object] | None = None,
             remaps: Iterable[str] = (), ros_args: Sequence[str] = (),
             ament_prefix_path: str | None = None, **spec) -> NodeSpec:
    """A NodeSpec that runs ``PKG EXE`` as `ros2 run` does. Raises ExecutableNotFound."""
    path = find_executable(package, executable, ament_prefix_path)
    command = [str(path), *args, *ros_arguments(namespace, params_file, params, remaps, ros_args)]
    spec.setdefault('python_node', True)
    return NodeSpec(name=spec.pop('name', executable), command=command, **spec)


def describe_exit(code: int | None) -> str:
    if code is None:
        return 'still running'
    if code < 0:
        try:
            return f'killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'killed by signal {-code}'
    return f'exit status {code}'


def _die_with_parent() -> None:     # pragma: no cover - runs in the child between fork and exec
    """If the supervisor dies (even by SIGKILL), its nodes get SIGTERM instead of running on.
    (The nodes also watch their parent pid, PARENT_ENV: tigerbug.ros.main.)"""
    parent = int(os.environ.get(PARENT_ENV, '0') or 0)
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except Exception:   # noqa: BLE001 - not Linux: no such guarantee
        pass
    if parent and os.getppid() != parent:      # the supervisor died before the prctl
        os._exit(1)


class _Child:
    def __init__(self, spec: NodeSpec):
        self.spec = spec
        self.proc: subprocess.Popen | None = None
        self.reader: threading.Thread | None = None
        self.started_at = 0.0
        self.starts = 0
        self.failures = 0                    # quick failures in a row
        self.restart_at: float | None = None # pending restart (monotonic time)
        self.exit_codes: list[int] = []
        self.final_code: int | None = None
        self.stop_signal_sent: str | None = None
        self.stop_sent_at: float | None = None
        self.exited_at: float | None = None
        self.taking_terminal = False         # a foreground node between its announcement and its start

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None


class Supervisor:
    """Start, watch, restart and stop a set of node processes.

    ``run()`` does it all for a command line (signal handlers, loop, exit status). Programs that
    drive the graph themselves (the demo, tests) call ``start()``, then ``poll()`` regularly, then
    ``shutdown()``.
    """

    def __init__(self, specs: Sequence[NodeSpec], env: Mapping[str, str] | None = None,
                 out: IO[str] | None = None, backoff: Sequence[float] = BACKOFF,
                 max_restarts: int = 5, stable_after: float = 10.0, grace: float = 5.0,
                 start_timeout: float = 30.0, colour: bool | None = None, log: IO[str] | None = None):
        names = [s.name for s in specs]
        if len(set(names)) != len(names):
            raise ValueError(f'node names must be unique: {names}')
        if sum(s.foreground for s in specs) > 1:
            raise ValueError('at most one node can run in the foreground')
        self.children = [_Child(s) for s in specs]
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault('PYTHONUNBUFFERED', '1')
        self.out = out if out is not None else sys.stdout
        # Every line also goes to ``log``; while a foreground node owns the terminal, only there
        # (lines printed under a full-screen teleop would scramble it).
        self.log = log
        self.backoff = tuple(backoff)
        self.max_restarts = max_restarts
        self.stable_after = stable_after
        self.grace = grace
        self.start_timeout = start_timeout
        if colour is None:
            colour = hasattr(self.out, 'isatty') and self.out.isatty() and not os.environ.get('NO_COLOR')
        self.colour = colour
        self.width = max([len(SUPERVISOR), *map(len, names)])
        self._lock = threading.Lock()
        self._stop_requested = False
        self._stop_reason = ''
        self._force = False
        self._exit_status: int | None = None     # set when the graph must end (foreground done, gave up)
        self._tty_state = None

    # ---- output ---------------------------------------------------------------------------
    def _prefix(self, name: str) -> str:
        label = f'[{name}]'.ljust(self.width + 2)
        if not self.colour:
            return label
        if name == SUPERVISOR:
            return f'\033[1m{label}\033[0m'
        idx = [c.spec.name for c in self.children].index(name) if name in self.names else 0
        return f'\033[{_COLOURS[idx % len(_COLOURS)]}m{label}\033[0m'

    @property
    def names(self) -> list[str]:
        return [c.spec.name for c in self.children]

    def emit(self, name: str, line: str) -> None:
        with self._lock:
            quiet = self.log is not None and any(c.spec.foreground and (c.alive or c.taking_terminal)
                                                 for c in self.children)
            for stream, coloured in ((self.log, False), (None if quiet else self.out, self.colour)):
                if stream is None:
                    continue
                try:
                    prefix = self._prefix(name) if coloured else f'[{name}]'.ljust(self.width + 2)
                    stream.write(f'{prefix} {line}\n')
                    stream.flush()
                except (ValueError, OSError):     # output closed under us (e.g. a broken pipe)
                    pass

    def say(self, message: str) -> None:
        self.emit(SUPERVISOR, message)

    def _pump(self, child: _Child, stream) -> None:
        for raw in iter(stream.readline, b''):
            self.emit(child.spec.name, raw.decode('utf-8', 'replace').rstrip('\r\n'))
        stream.close()

    # ---- starting -------------------------------------------------------------------------
    def _spawn(self, child: _Child) -> None:
        spec = child.spec
        env = dict(self.env)
        if spec.env:
            env.update(spec.env)
        env[PARENT_ENV] = str(os.getpid())
        os.environ[PARENT_ENV] = env[PARENT_ENV]    # read by _die_with_parent in the child
        if spec.foreground:
            if self.log is not None and getattr(self.log, 'name', None):
                self.say(f'{spec.name} takes this terminal; the other nodes\' output goes to {self.log.name}')
            if self._tty_state is None and sys.stdin.isatty():
                import termios
                self._tty_state = termios.tcgetattr(sys.stdin.fileno())
            # Same process group as the supervisor: it owns the terminal (reads keys, gets Ctrl-C).
            # From the announcement on, the others' output goes to the log only: the fork and exec
            # of Popen take a while, and lines in between would reach the terminal after it
            child.taking_terminal = True
            try:
                child.proc = subprocess.Popen(spec.command, env=env, preexec_fn=self._preexec(spec))
            finally:
                child.taking_terminal = False
        else:
            # Own session: the terminal's Ctrl-C reaches only the supervisor, which forwards it once.
            child.proc = subprocess.Popen(spec.command, env=env, stdin=subprocess.DEVNULL,
                                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                          start_new_session=True, preexec_fn=self._preexec(spec))
            child.reader = threading.Thread(target=self._pump, args=(child, child.proc.stdout),
                                            name=f'out-{spec.name}', daemon=True)
            child.reader.start()
        child.started_at = time.monotonic()
        child.exited_at = None
        child.starts += 1
        child.restart_at = None

    def start(self) -> None:
        """Start every node in order, waiting for ``wait_for_path`` where given.
        Raises StartError (after stopping what was started) if a node cannot be started."""
        for child in self.children:
            if self._stop_requested:
                return
            try:
                self._spawn(child)
            except OSError as exc:
                self.say(f'cannot start {child.spec.name}: {exc}')
                self.shutdown()
                raise StartError(f'{child.spec.name}: {exc}') from exc
            self.say(f'started {child.spec.name} (pid {child.proc.pid}): {" ".join(child.spec.command)}')
            if child.spec.wait_for_path:
                if not self._wait_for_path(child):
                    self.shutdown()
                    raise StartError(f'{child.spec.name} did not create {child.spec.wait_for_path}')

    @staticmethod
    def _preexec(spec: NodeSpec):
        if not spec.python_node:
            return _die_with_parent

        def preexec() -> None:      # pragma: no cover - in the child between fork and exec
            _die_with_parent()
            signal.signal(signal.SIGINT, signal.SIG_IGN)   # Python keeps SIG_IGN until it sets its own
            # ... and blocked: seen under load, a node's interpreter took a SIGINT as a
            # KeyboardInterrupt while importing `site` (a traceback). The node unblocks it once its
            # own handler is in place (tigerbug.ros.main, the recorder, the keyboard teleop).
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        return preexec

    def _wait_for_path(self, child: _Child) -> bool:
        path = Path(child.spec.wait_for_path)
        deadline = time.monotonic() + self.start_timeout
        while not path.exists():
            if self._stop_requested:
                return True
            if not child.alive:
                self.say(f'{child.spec.name} exited ({describe_exit(child.proc.poll())}) before creating {path}')
                return False
            if time.monotonic() > deadline:
                self.say(f'{child.spec.name} did not create {path} within {self.start_timeout:.0f} s')
                return False
            time.sleep(0.05)
        return True

    # ---- watching -------------------------------------------------------------------------
    def poll(self) -> int | None:
        """One round of watching: notice exits, restart with back-off.
        Returns an exit status once the graph should end (the foreground node finished, or a node
        could not be started), else None."""
        now = time.monotonic()
        for child in self.children:
            if self._stop_requested or self._exit_status is not None:
                break
            if child.proc is None:
                continue
            code = child.proc.poll()
            if code is None:
                if child.failures and now - child.started_at > self.stable_after:
                    child.failures = 0        # it ran long enough: back-off starts over
                continue
            if child.restart_at is not None:
                if now >= child.restart_at:
                    self._restart(child)
                continue
            # It has just exited on its own.
            if child.reader is not None:
                child.reader.join(1.0)
            child.exit_codes.append(code)
            ran = now - child.started_at
            if child.spec.foreground:
                self.say(f'{child.spec.name} finished ({describe_exit(code)}); stopping the graph')
                self._restore_tty()
                child.final_code = code
                self._exit_status = 0 if code == 0 else 1
                break
            if not child.spec.restart:
                self.say(f'{child.spec.name} exited ({describe_exit(code)}); not restarted')
                child.final_code = code
                continue
            child.failures = child.failures + 1 if ran < self.stable_after else 1
            if child.failures > self.max_restarts:
                self.say(f'{child.spec.name} exited ({describe_exit(code)}) {child.failures} times in a row '
                         f'within {self.stable_after:.0f} s of starting: it could not start; giving up')
                child.final_code = code
                self._exit_status = 1
                break
            delay = self.backoff[min(child.failures - 1, len(self.backoff) - 1)]
            child.restart_at = now + delay
            self.say(f'{child.spec.name} exited ({describe_exit(code)}) after {ran:.1f} s; '
                     f'restarting in {delay:g} s (restart {child.failures} of at most {self.max_restarts} in a row)')
        return self._exit_status

    def _restart(self, child: _Child) -> None:
        try:
            self._spawn(child)
        except OSError as exc:
            self.say(f'cannot restart {child.spec.name}: {exc}')
            child.final_code = 127
            self._exit_status = 1
            return
        self.say(f'restarted {child.spec.name} (pid {child.proc.pid})')

    # ---- stopping -------------------------------------------------------------------------
    def request_stop(self, reason: str = 'stop requested') -> None:
        """Ask ``run()`` to stop the graph (safe to call from a signal handler); a second call
        while stopping shortens the grace periods."""
        if self._stop_requested:
            self._force = True
        self._stop_requested = True
        self._stop_reason = reason

    def _signal(self, child: _Child, sig: int) -> None:
        if not child.alive:
            return
        try:
            if child.spec.foreground:
                child.proc.send_signal(sig)
            else:
                os.killpg(child.proc.pid, sig)     # the node and anything it started
        except ProcessLookupError:
            pass

    def shutdown(self) -> int:
        """Stop every node, stage by stage. Returns 0 if every node exited with status 0."""
        self._stop_requested = True
        for child in self.children:
            child.restart_at = None
        for stage in sorted({c.spec.stage for c in self.children}):
            group = [c for c in self.children if c.spec.stage == stage and c.alive]
            if not group:
                continue
            for child in group:
                if child.spec.foreground and self._stop_reason == 'SIGINT':
                    # The terminal sent Ctrl-C to the foreground node as well: give it a moment
                    # to finish by itself before forwarding another one.
                    if self._wait([child], 1.0):
                        continue
                child.stop_signal_sent = 'SIGINT'
                child.stop_sent_at = time.monotonic()
                self._signal(child, signal.SIGINT)
            for sig, wait in ((signal.SIGTERM, self.grace), (signal.SIGKILL, 2.0)):
                left = self._wait(group, 0.5 if self._force else wait)
                if left:
                    break
                for child in group:
                    if child.alive:
                        self.say(f'{child.spec.name} still running {wait:g} s after '
                                 f'{child.stop_signal_sent}; sending {sig.name}')
                        child.stop_signal_sent = sig.name
                        self._signal(child, sig)
            self._wait(group, 5.0)
            for child in group:
                if child.stop_sent_at is not None and child.proc.poll() is not None:
                    self.say(f'{child.spec.name} stopped: {describe_exit(child.proc.returncode)}, '
                             f'{child.exited_at - child.stop_sent_at:.1f} s after SIGINT')
        clean = True
        for child in self.children:
            if child.proc is None:
                continue
            if child.reader is not None:
                child.reader.join(2.0)
            code = child.proc.poll()
            if child.final_code is None or child.stop_signal_sent:
                child.final_code = code
            if child.stop_signal_sent:
                if code == 0:
                    continue
                clean = False
                self.say(f'{child.spec.name} did not stop cleanly ({describe_exit(code)} after '
                         f'{child.stop_signal_sent})')
            elif child.final_code not in (0, None):
                clean = False
        self._restore_tty()
        running = [c for c in self.children if c.stop_signal_sent]
        if clean:
            self.say(f'all {len(running)} running nodes stopped cleanly' if running else 'nothing to stop')
        return 0 if clean else 1

    def _wait(self, group: Sequence[_Child], timeout: float) -> bool:
        """Wait until every process in ``group`` exited; True if they all did within ``timeout``.
        A Python node still at SIGINT gets it again every RESEND_S (it may have been starting)."""
        deadline = time.monotonic() + timeout
        resend = time.monotonic() + RESEND_S
        while True:
            now = time.monotonic()
            if now >= resend:
                resend = now + RESEND_S
                for c in group:
                    if c.spec.python_node and not c.spec.foreground and c.stop_signal_sent == 'SIGINT':
                        self._signal(c, signal.SIGINT)
            for c in group:
                if c.exited_at is None and c.proc is not None and c.proc.poll() is not None:
                    c.exited_at = now
            if not any(c.alive for c in group):
                return True
            if now > deadline:
                return False
            time.sleep(0.02)

    def _restore_tty(self) -> None:
        if self._tty_state is not None:
            import termios
            try:
                termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, self._tty_state)
            except (termios.error, OSError):
                pass

    # ---- all of it ------------------------------------------------------------------------
    def run(self) -> int:
        """Start the graph, watch it until Ctrl-C / SIGTERM / the foreground node ends, stop it.
        Returns the exit status for the command line."""
        handlers = {}

        def on_signal(signum, _frame):
            name = signal.Signals(signum).name
            if self._stop_requested:
                self.say(f'{name} again: stopping faster')
            self.request_stop(name)
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            handlers[sig] = signal.signal(sig, on_signal)
        try:
            try:
                self.start()
            except StartError as exc:
                self.say(f'could not start the graph: {exc}')
                return 1
            status = None
            while not self._stop_requested:
                status = self.poll()
                if status is not None:
                    break
                time.sleep(0.1)
            if self._stop_requested:
                self.say(f'{self._stop_reason}: stopping {len(self.children)} nodes')
            clean = self.shutdown()
            return status if status is not None and status != 0 else clean
        finally:
            for sig, handler in handlers.items():
                signal.signal(sig, handler)

    def pids(self) -> dict[str, int | None]:
        return {c.spec.name: (c.proc.pid if c.alive else None) for c in self.children}


class StartError(RuntimeError):
    """A node of the graph could not be started."""


# ---- the TigerBug graph ---------------------------------------------------------------------------
GAITS = gait_names()           # the registry's (tigerbug.gait)


def parse_node_param(text: str) -> tuple[str | None, str, str]:
    """``[NODE:]NAME:=VALUE`` -> (node or None for every node, name, value as YAML text)."""
    left, sep, value = text.partition(':=')
    if not sep or not left:
        raise ValueError(f'parameter {text!r} is not [NODE:]NAME:=VALUE')
    node, _, name = left.rpartition(':')
    return (node or None), name, value


def parse_remap(text: str) -> str:
    """``[NODE:]FROM:=TO`` as rcl takes it after ``-r``; ValueError if it is not one."""
    left, sep, right = text.partition(':=')
    if not sep or not left or not right or ' ' in text:
        raise ValueError(f'remapping {text!r} is not FROM:=TO (e.g. cmd_vel:=/nav/cmd_vel)')
    return text


# Nodes with frames in their messages: they get frame_prefix under a namespace.
FRAMED_NODES = ('virtual_tigerbug', 'state_publisher', 'robot_state_publisher', 'posture_controller',
                'gait_controller', 'teleop_keyboard')


def namespaced_params_file(path: str, namespace: str | None, nodes: Sequence[str], out: Path) -> tuple[Path, list[str]]:
    """A copy of the parameter file ``path`` at ``out`` in which a plain node-name key
    (``gait_controller:``) names that node in ``namespace`` (rcl matches keys against the fully
    qualified node name, so under a namespace such a key would silently apply to nothing).
    Returns (the file to pass, warnings: keys that match no node of the graph). ValueError if the
    file is not a ROS parameter file."""
    import fnmatch
    import yaml
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'parameter file {path}: {exc}') from None
    if not isinstance(data, dict) or not all(
            isinstance(v, dict) and isinstance(v.get('ros__parameters'), dict) for v in data.values()):
        raise ValueError(f'parameter file {path} is not NODE: {{ros__parameters: {{NAME: VALUE}}}} for each node')
    ns = normalize_namespace(namespace) or ''
    fqns = [f'{ns}/{n}' for n in nodes]
    rewritten, warnings = {}, []
    for key, value in data.items():
        key = str(key)
        full = key if key.startswith('/') else f'{ns}/{key}'
        pattern = full.replace('**', '*')
        if not any(fnmatch.fnmatchcase(f, pattern) for f in fqns):
            warnings.append(f'parameter file {path}: {key!r} matches no node of the graph '
                            f'({", ".join(fqns)}); its parameters apply to nothing')
        rewritten[full] = value
    out.write_text(yaml.safe_dump(rewritten, sort_keys=False))
    return out, warnings


#: the process of `tigerbug up --one-process`: (package, executable) of tigerbug_control.robot_side
ROBOT_SIDE = ('tigerbug_control', 'robot_side')


def composed(specs: Sequence[NodeSpec], ament_prefix_path: str | None = None) -> NodeSpec:
    """One process running the nodes of ``specs`` (ROBOT_SIDE: ``--node NAME ARGS...`` for each,
    its arguments those of its own command line), stopped at the stage of the last of them to stop
    (the driver's: after the controllers, it stops them first itself)."""
    path = find_executable(*ROBOT_SIDE, ament_prefix_path)
    command = [str(path)]
    for spec in specs:
        command += ['--node', spec.name, *spec.command[1:]]
    return NodeSpec(name=ROBOT_SIDE[1], command=command, stage=max(s.stage for s in specs), python_node=True)


def state_publisher_spec(node, ament_prefix_path: str | None, workdir: Path, prefix: str) -> NodeSpec:
    """robot_state_publisher where it is installed (a full Jazzy), fed the installed URDF; else
    the project's state_publisher, which publishes the same topics."""
    from ..ros.ament import share_directory
    try:
        find_executable('robot_state_publisher', 'robot_state_publisher', ament_prefix_path)
    except ExecutableNotFound:
        return node('tigerbug_driver', 'state_publisher', {}, stage=1)
    import yaml
    urdf = share_directory('tigerbug_driver', ament_prefix_path) / 'urdf' / 'tigerbug.urdf'
    params = workdir / 'robot_state_publisher.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'robot_description': urdf.read_text(), 'frame_prefix': prefix}}}))
    return node('robot_state_publisher', 'robot_state_publisher', {}, stage=1,
                ros_args=['--params-file', str(params)], python_node=False)   # C++: its own SIGINT


def tigerbug_graph(*, sim: bool = False, port: str | None = None, gait: str | None = None,
                   teleop: bool = False, params_file: str | None = None, namespace: str | None = None,
                   record: str | None = None, params: Sequence[str] = (), workdir: str | None = None,
                   record_storage: str = 'mcap', ament_prefix_path: str | None = None,
                   on_exit: str | None = None, remaps: Sequence[str] = (),
                   warn=None, physics: str | None = None,
                   terrain: str | None = None, one_process: bool = False) -> list[NodeSpec]:
    """The NodeSpecs of `tigerbug up`, in start order. Raises ExecutableNotFound / ValueError.

    With ``sim`` the virtual TigerBug creates its SSC-32 pseudo-terminal at ``<workdir>/ssc32``
    and the driver is pointed at it; otherwise the driver opens ``port`` (its default if None).
    ``remaps`` (``[NODE:]FROM:=TO``) go to every node as ``-r``. Under ``namespace`` the framed
    nodes get ``frame_prefix`` NS/ (unless given), and ``params_file`` is passed as a copy in
    ``workdir`` whose plain node-name keys name the nodes in that namespace. ``warn(text)`` is
    told what the parameter file sets for no node.
    ``physics`` and ``terrain`` (with ``sim``) are virtual_tigerbug's parameters of those names.
    ``one_process``: ssc32_driver, posture_controller and gait_controller as the nodes of one
    process (``robot_side``, ROBOT_SIDE), each given the arguments its own process would get."""
    if sim and port:
        raise ValueError('--sim and --port exclude each other: the simulated robot has its own port')
    if (physics or terrain) and not sim:
        raise ValueError('--physics and --terrain choose the virtual robot: they need --sim')
    if gait is not None and gait not in GAITS:
        raise ValueError(f"unknown gait {gait!r} (one of {', '.join(GAITS)})")
    per_node: dict[str | None, dict[str, str]] = {}
    for text in params:
        node, name, value = parse_node_param(text)
        per_node.setdefault(node, {})[name] = value
    remaps = [parse_remap(r) for r in remaps]
    if workdir is None:
        import tempfile
        workdir = tempfile.mkdtemp(prefix='tigerbug-')
    ns = normalize_namespace(namespace)
    prefix = ns.strip('/') + '/' if ns else ''
    files: list[str] = []
    if params_file:
        names = (['virtual_tigerbug'] if sim else []) + [
            'ssc32_driver', 'state_publisher', 'robot_state_publisher', 'posture_controller',
            'gait_controller'] + (['teleop_keyboard'] if teleop else [])
        path, warnings = namespaced_params_file(params_file, namespace, names, Path(workdir) / 'params.yaml')
        files.append(str(path))
        for text in warnings:
            if warn is not None:
                warn(text)
            else:
                print(f'tigerbug up: warning: {text}', file=sys.stderr)

    def node(package, executable, own: Mapping[str, object], **spec) -> NodeSpec:
        framed = {'frame_prefix': prefix} if prefix and executable in FRAMED_NODES else {}
        merged = {**framed, **per_node.get(None, {}), **own, **per_node.get(executable, {})}
        return ros_node(package, executable, namespace=namespace, params_file=files[0] if files else None,
                        params=merged, remaps=remaps, ament_prefix_path=ament_prefix_path, **spec)

    specs: list[NodeSpec] = []
    driver_params: dict[str, object] = {}
    if sim:
        link = str(Path(workdir) / 'ssc32')
        own: dict[str, object] = {'port_link': link}
        if physics:
            own['physics'] = physics
        if terrain:
            # a file given relative to where `tigerbug up` runs (the node may run elsewhere)
            own['terrain'] = os.path.abspath(terrain) if os.path.exists(terrain) else terrain
        specs.append(node('tigerbug_driver', 'virtual_tigerbug', own, stage=3, wait_for_path=link))
        driver_params['port'] = link
    elif port:
        driver_params['port'] = port
    if on_exit:
        driver_params['on_exit'] = on_exit       # the servos at shutdown: hold the pose or relax
    if record:
        command = [sys.executable, '-m', 'tigerbug.cli', 'record', os.path.abspath(record), '--storage', record_storage]
        if normalize_namespace(namespace):
            command += ['--namespace', normalize_namespace(namespace)]
        specs.append(NodeSpec('recorder', command, stage=4, restart=False, python_node=True))
    robot_side = [node('tigerbug_driver', 'ssc32_driver', driver_params, stage=2),
                  node('tigerbug_control', 'posture_controller', {}, stage=1),
                  node('tigerbug_control', 'gait_controller', {'gait': gait} if gait else {}, stage=1)]
    if one_process:
        specs.append(composed(robot_side, ament_prefix_path))
        specs.append(state_publisher_spec(node, ament_prefix_path, Path(workdir), prefix))
    else:
        specs += [robot_side[0], state_publisher_spec(node, ament_prefix_path, Path(workdir), prefix),
                  *robot_side[1:]]
    if teleop:
        specs.append(node('tigerbug_teleop', 'teleop_keyboard', {}, stage=0, foreground=True, restart=False))
    known = {s.name for s in specs} | ({s.name for s in robot_side} if one_process else set())
    unknown = sorted(set(per_node) - {None} - known)
    if unknown:
        raise ValueError(f"--param for unknown node(s) {', '.join(unknown)} (nodes: {', '.join(sorted(known))})")
    return specs
