"""The main() every TigerBug node shares: init, spin, and a clean exit (status 0) on SIGINT/SIGTERM."""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


class _Stop:
    """SIGINT/SIGTERM: a KeyboardInterrupt until the node spins, then a flag the spin loop checks
    (so a signal never interrupts a callback half way, e.g. a serial write, nor the shutdown
    hook)."""

    def __init__(self):
        self.spinning = False
        self.event = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, *_):
        self.event.set()
        if not self.spinning:
            raise KeyboardInterrupt


def _spin_events(node, stop: _Stop) -> None:
    """Spin ``node`` on rclpy's events executor (callbacks dispatched from C++: a fraction of the
    wait-set executor's per-message cost in Python) until SIGINT/SIGTERM or rclpy shutdown. Its
    ``spin`` does not return on a signal, so the loop takes what is ready, 0.1 s at most at a
    time, and checks the flag the Python signal handlers set."""
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    stop.spinning = True
    while not stop.event.is_set() and node.context.ok():
        executor.spin_once(timeout_sec=0.1)


def run_node(make_node: Callable[[], object], args=None, multithreaded: bool = False,
             on_shutdown: Callable[[object], None] | None = None) -> int:
    """Create the node with ``make_node()`` and spin it until Ctrl-C / SIGTERM / rclpy shutdown.

    ``on_shutdown(node)`` runs once before the node is destroyed (e.g. relax the servos)."""
    # The events executor unless multithreaded (or TIGERBUG_EXECUTOR=single: rclpy's wait-set
    # SingleThreadedExecutor, as before).
    events = not multithreaded and os.environ.get('TIGERBUG_EXECUTOR', 'events') != 'single'
    rclpy.init(args=sys.argv if args is None else args,
               signal_handler_options=SignalHandlerOptions.NO if events else SignalHandlerOptions.ALL)
    stop = _Stop() if events else None
    if not events:      # SIGTERM (what a supervisor sends) shuts down like SIGINT does.
        signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = None
    try:
        node = make_node()
        if stop is not None:
            _spin_events(node, stop)
        else:
            executor = MultiThreadedExecutor() if multithreaded else SingleThreadedExecutor()
            executor.add_node(node)
            executor.spin()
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
        rclpy.try_shutdown()
    return 0
