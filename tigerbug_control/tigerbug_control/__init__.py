"""tigerbug_control: the nodes' package. Run as a node (`lib/tigerbug_control/<exe>`), a Ctrl-C / SIGTERM that arrives
while the node is still importing (its first second) ends it cleanly with status 0 instead of a
KeyboardInterrupt traceback; tigerbug.ros.main takes over the signals once the node starts."""
import os as _os
import signal as _signal
import sys as _sys


def _stop_while_importing(*_):
    _os._exit(0)            # nothing started yet: no port, no node (a SystemExit would be half an import)


if _os.path.basename(_os.path.dirname(_sys.argv[0] if _sys.argv else '')) == __name__:
    for _sig in (_signal.SIGINT, _signal.SIGTERM):
        _signal.signal(_sig, _stop_while_importing)
