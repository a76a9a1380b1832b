"""The main() every TigerBug node shares: init, spin, and a clean exit (status 0) on SIGINT/SIGTERM."""
from __future__ import annotations

import signal
import sys
import time
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor


def run_node(make_node: Callable[[], object], args=None, multithreaded: bool = False,
             on_shutdown: Callable[[object], None] | None = None) -> int:
    """Create the node with ``make_node()`` and spin it until Ctrl-C / SIGTERM / rclpy shutdown.

    ``on_shutdown(node)`` runs once before the node is destroyed (e.g. relax the servos)."""
    rclpy.init(args=sys.argv if args is None else args)
    # SIGTERM (what a supervisor sends) shuts down like SIGINT does.
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = None
    try:
        node = make_node()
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
