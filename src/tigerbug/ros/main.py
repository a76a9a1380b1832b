"""The main() every TigerBug node shares: init, spin, and a clean exit (status 0) on SIGINT/SIGTERM;
``run_nodes``: several nodes in one process, each on a thread of its own."""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


#: A supervisor (``tigerbug up``) puts its pid here: a node whose parent is gone stops by itself.
PARENT_ENV = 'TIGERBUG_PARENT_PID'
#: s a node has to finish its shutdown once its supervisor died, before it exits hard
ORPHAN_GRACE_S = 5.0
#: A directory: each node profiles its spin thread with cProfile and writes
#: ``<dir>/<node>.<pid>.prof`` when it stops (bench/nodes.py --profile; read with pstats).
PROFILE_ENV = 'TIGERBUG_PROFILE'


def _profiler():
    """A running cProfile.Profile if PROFILE_ENV names a directory, else None. Threads the node
    starts (e.g. the driver's serial thread) are profiled too, each into
    ``<dir>/thread.<pid>.<thread name>.prof`` when it ends."""
    if not os.environ.get(PROFILE_ENV):
        return None
    import cProfile
    run = threading.Thread.run

    def profiled_run(thread):
        p = cProfile.Profile(time.thread_time)
        p.enable()
        try:
            run(thread)
        finally:
            _dump_profile(p, f'thread.{os.getpid()}.{thread.name}', with_pid=False)

    threading.Thread.run = profiled_run           # type: ignore[method-assign]
    prof = cProfile.Profile(time.thread_time)     # CPU time of the spin thread, not wall time
    prof.enable()
    return prof


def _dump_profile(prof, name: str, with_pid: bool = True) -> None:
    prof.disable()
    directory = os.environ[PROFILE_ENV]
    os.makedirs(directory, exist_ok=True)
    prof.dump_stats(os.path.join(directory, f'{name}.{os.getpid()}.prof' if with_pid else f'{name}.prof'))


def _stopped(stop: '_Stop', prof, name: str) -> None:
    """The end of a process's nodes, once they are destroyed: the profile saved (if one ran),
    rclpy shut down, the stop marked finished (and a hard exit armed, ``_Stop.exit_soon``), and a supervisor's
    repeated SIGINT or SIGTERM ignored so that it cannot kill the interpreter while it exits."""
    if prof is not None:
        _dump_profile(prof, name)
    rclpy.try_shutdown()
    stop.finished.set()
    stop.exit_soon()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


class _Stop:
    """SIGINT/SIGTERM: a flag the spin loop checks (so a signal never interrupts rclpy's start-up,
    a callback half way, e.g. a serial write, nor the shutdown hook), and a KeyboardInterrupt only
    while the node is being made (``interruptible``: its constructor may block, e.g. on a port).
    The handler only sets flags: no lock is taken in it, so signals arriving together (the
    supervisor's SIGINT, its death's SIGTERM) cannot deadlock it.

    Under a supervisor (PARENT_ENV set), a watcher thread also stops the node when the supervisor
    is gone (re-parented: even if the PR_SET_PDEATHSIG signal was missed), and exits the process
    hard if the shutdown does not finish within ORPHAN_GRACE_S."""

    def __init__(self):
        self.interruptible = False
        self.event = threading.Event()
        self.finished = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})   # blocked by `tigerbug up`
        parent = os.environ.get(PARENT_ENV, '')
        if parent.isdigit():
            threading.Thread(target=self._watch_parent, args=(int(parent),), name='parent-watch',
                             daemon=True).start()

    def _on_signal(self, *_):
        self.event.set()
        if self.interruptible:
            raise KeyboardInterrupt

    def _watch_parent(self, parent: int) -> None:
        while os.getppid() == parent:
            if self.finished.wait(0.2):
                return      # shut down with the supervisor alive: exit_soon() bounds the rest
        self.event.set()
        if not self.finished.wait(ORPHAN_GRACE_S):
            os._exit(1)

    def exit_soon(self) -> None:
        """The node has shut down: if the process is still alive ORPHAN_GRACE_S later (a thread
        holding the interpreter's exit, a hung atexit hook), it exits hard with status 0. A daemon
        thread, so a process that exits normally is not held by it. Without this, a node whose
        supervisor's death signal (PR_SET_PDEATHSIG) stopped it could hang on as an orphan with
        SIGINT/SIGTERM ignored."""
        def exit_hard() -> None:
            time.sleep(ORPHAN_GRACE_S)
            os._exit(0)
        threading.Thread(target=exit_hard, name='exit-watch', daemon=True).start()


def _spin_until_stopped(executor, node, stop: _Stop) -> None:
    executor.add_node(node)
    while not stop.event.is_set() and node.context.ok():
        executor.spin_once(timeout_sec=0.1)


def _spin_events(node, stop: _Stop) -> None:
    """Spin ``node`` on rclpy's events executor (callbacks dispatched from C++: a fraction of the
    wait-set executor's per-message cost in Python) until SIGINT/SIGTERM or rclpy shutdown. Its
    ``spin`` does not return on a signal, so the loop takes what is ready, 0.1 s at most at a
    time, and checks the flag the Python signal handlers set."""
    from rclpy.experimental import EventsExecutor
    _spin_until_stopped(EventsExecutor(context=node.context), node, stop)


#: (exception types, what was refused): see run_node's ``refused``
Refusal = tuple[type[BaseException] | tuple[type[BaseException], ...], str]


def run_node(make_node: Callable[[], object], args=None, multithreaded: bool = False,
             on_shutdown: Callable[[object], None] | None = None,
             refused: Sequence[Refusal] = (), program: str = '') -> int:
    """Create the node with ``make_node()`` and spin it until Ctrl-C / SIGTERM / rclpy shutdown
    (or, under a supervisor, until the supervisor is gone).

    ``on_shutdown(node)`` runs once before the node is destroyed (e.g. relax the servos).
    A subscription callback that needs each message's MessageInfo: ``tigerbug.ros.subscriptions``.
    ``refused``: (exception types, what) pairs, the first that matches wins: such an exception is
    a refusal (a bad calibration, parameter, file): after the clean-up, one line
    ``<program>: <what>: <exception>`` (``<program>: <exception>`` for an empty what) on stderr
    and exit status 1, no traceback."""
    kinds = tuple(k for ks, _ in refused for k in (ks if isinstance(ks, tuple) else (ks,)))
    try:
        return _run_node(make_node, args, multithreaded, on_shutdown)
    except kinds as exc:
        what = next(w for ks, w in refused if isinstance(exc, ks))
        print(f'{program}: {what + ": " if what else ""}{exc}', file=sys.stderr, flush=True)
        return 1


def _run_node(make_node: Callable[[], object], args, multithreaded: bool,
              on_shutdown: Callable[[object], None] | None) -> int:
    # The events executor unless multithreaded (or TIGERBUG_EXECUTOR=single:
    # rclpy's wait-set SingleThreadedExecutor). Signals are always handled by _Stop's flag.
    events = (not multithreaded
              and os.environ.get('TIGERBUG_EXECUTOR', 'events') != 'single')
    stop = _Stop()      # from here a signal sets a flag: rclpy.init is never interrupted half way
    rclpy.init(args=sys.argv if args is None else args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    name = 'node'
    prof = _profiler()
    try:
        if stop.event.is_set():         # stopped while starting: nothing to make
            raise KeyboardInterrupt
        stop.interruptible = True
        try:
            node = make_node()
        finally:
            stop.interruptible = False
        name = getattr(node, 'get_name', lambda: 'node')()
        if events:
            _spin_events(node, stop)
        else:
            executor = MultiThreadedExecutor() if multithreaded else SingleThreadedExecutor()
            _spin_until_stopped(executor, node, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # A SIGINT while the executor takes a message can surface as a RuntimeError from rclpy's
        # take ("Unable to convert call argument ...") instead of KeyboardInterrupt; rclpy's signal
        # handler shuts the context down within milliseconds. That is the shutdown, not a fault.
        deadline = time.monotonic() + 0.5
        while rclpy.ok() and time.monotonic() < deadline:
            time.sleep(0.005)
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            if on_shutdown is not None:
                try:
                    on_shutdown(node)
                except Exception as exc:  # noqa: BLE001 - shutdown must finish
                    print(f'{getattr(node, "get_name", lambda: "node")()}: shutdown hook failed: {exc}',
                          file=sys.stderr)
            node.destroy_node()
        _stopped(stop, prof, name)
    return 0


# ---- several nodes in one process (`tigerbug up --one-process`) ----
@dataclass(frozen=True)
class Part:
    """One node of a composed process (``run_nodes``): ``make(**options)`` builds it with the
    rclpy Node options ``cli_args`` (its own ``--ros-args ...``, as its own process would get
    them) and ``use_global_arguments=False``; ``on_shutdown`` and ``refused`` as run_node's, a
    refusal ending the process with ``refused_status``."""
    name: str
    make: Callable[..., object]
    cli_args: Sequence[str] = ()
    on_shutdown: Callable[[object], None] | None = None
    refused: Sequence[Refusal] = ()
    refused_status: int = 1


#: PR_SET_NAME: the calling thread's name in /proc/<pid>/task/<tid>/comm (15 characters)
_PR_SET_NAME = 15


def _name_thread(name: str) -> None:
    """Name the calling OS thread (Python 3.11's threading names only its own objects; the name
    in /proc is what a bench reads each node's CPU time by). Threads it starts inherit the name."""
    try:
        import ctypes
        ctypes.CDLL(None).prctl(_PR_SET_NAME, ctypes.c_char_p(name.encode()[:15]), 0, 0, 0)
    except Exception:   # noqa: BLE001 - not Linux: the threads keep the process' name
        pass


class _NodeThread:
    """A node of a composed process on a thread of its own (named after it): built there (so
    its own threads, e.g. the driver's serial thread, carry its name), then spun on its own
    events executor until ``stop``."""

    def __init__(self, part: Part, stop: _Stop):
        self.part = part
        self.node: object | None = None
        self.error: BaseException | None = None
        self.made = threading.Event()
        self._stop = stop
        self.thread = threading.Thread(target=self._run, name=part.name, daemon=True)

    def _run(self) -> None:
        _name_thread(self.part.name)
        try:
            self.node = self.part.make(cli_args=list(self.part.cli_args), use_global_arguments=False)
        except BaseException as exc:  # noqa: BLE001 - told to the main thread
            self.error = exc
            return
        finally:
            self.made.set()
        from rclpy.experimental import EventsExecutor
        try:
            _spin_until_stopped(EventsExecutor(context=self.node.context), self.node,  # type: ignore[attr-defined]
                                self._stop)
        except ExternalShutdownException:
            pass
        except BaseException as exc:  # noqa: BLE001 - told to the main thread
            if not self._stop.event.is_set():
                self.error = exc
        self._stop.event.set()          # one node stopped: the process stops


def run_nodes(parts: Sequence[Part], program: str, args: Sequence[str] | None = None) -> int:
    """``run_node`` for several nodes in one process: one rclpy context (one DDS participant),
    each node built and spun on a thread of its own (``_NodeThread``), built in the order given;
    until Ctrl-C / SIGTERM, rclpy shutdown, the supervisor's end or one node's end. Stopped in
    the reverse order (each ``on_shutdown`` just before its node is destroyed: the driver, given
    first, last). A node that cannot be made stops the others: a refusal is one line on stderr
    and its ``refused_status``, any other exception propagates (its traceback, status 1), as
    from the node's own process."""
    stop = _Stop()
    rclpy.init(args=[program] if args is None else list(args),
               signal_handler_options=SignalHandlerOptions.NO)
    running: list[_NodeThread] = []
    failed: _NodeThread | None = None
    prof = _profiler()
    try:
        for part in parts:
            if stop.event.is_set():
                break
            runner = _NodeThread(part, stop)
            running.append(runner)
            runner.thread.start()
            while not runner.made.wait(0.1) and not stop.event.is_set():
                pass
            if runner.error is not None:
                failed = runner
                break
        while failed is None and not stop.event.wait(0.1) and rclpy.ok():
            pass
    except KeyboardInterrupt:
        pass
    finally:
        stop.event.set()
        for runner in running:
            runner.thread.join(5.0)
        for runner in reversed(running):
            _finish(runner)
        _stopped(stop, prof, program)
    failed = failed or next((r for r in running if r.error is not None), None)
    if failed is None:
        return 0
    exc = failed.error
    assert exc is not None
    refusals = [(w, failed.part.refused_status) for ks, w in failed.part.refused if isinstance(exc, ks)]
    if not refusals:
        raise exc
    what, status = refusals[0]
    print(f'{failed.part.name}: {what + ": " if what else ""}{exc}', file=sys.stderr, flush=True)
    return status


def _finish(runner: _NodeThread) -> None:
    """A composed node's shutdown hook, then its destruction (whatever fails, the rest goes on)."""
    node = runner.node
    if node is None:
        return
    if runner.part.on_shutdown is not None:
        try:
            runner.part.on_shutdown(node)
        except Exception as exc:  # noqa: BLE001 - shutdown must finish
            print(f'{runner.part.name}: shutdown hook failed: {exc}', file=sys.stderr)
    try:
        node.destroy_node()  # type: ignore[attr-defined]
    except Exception as exc:  # noqa: BLE001 - shutdown must finish
        print(f'{runner.part.name}: destroy failed: {exc}', file=sys.stderr)
