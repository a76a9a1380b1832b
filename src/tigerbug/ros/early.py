"""A Ctrl-C / SIGTERM that arrives while a node is still importing (its first second, longer under
load) ends it cleanly with status 0 instead of a KeyboardInterrupt traceback.

Each node package's ``__init__`` (tigerbug_control, tigerbug_driver, tigerbug_teleop) calls
``exit_cleanly_while_importing(__name__)`` before anything else is imported: this module imports
only the standard library (and ``tigerbug`` / ``tigerbug.ros`` import nothing), so the handlers are
in place before the heavy imports (numpy, rclpy). ``tigerbug.ros.main.run_node`` takes the signals
over once the node starts.
"""
import os
import signal
import sys


def _stop_while_importing(*_) -> None:
    os._exit(0)            # nothing started yet: no port, no node (a SystemExit would be half an import)


def exit_cleanly_while_importing(package: str) -> None:
    """If this process runs one of ``package``'s executables (``lib/<package>/<exe>``, the way
    `ros2 run` and `tigerbug up` start a node), SIGINT and SIGTERM end it at once with status 0
    until the node's main loop installs its own handlers. Imported as a library (a test, a
    tool), the package changes no handler."""
    if os.path.basename(os.path.dirname(sys.argv[0] if sys.argv else '')) == package:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _stop_while_importing)


__all__ = ['exit_cleanly_while_importing']
