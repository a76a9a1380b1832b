"""tigerbug_control: the nodes' package. Run as a node (`lib/tigerbug_control/<exe>`), a Ctrl-C / SIGTERM that arrives
while the node is still importing ends it cleanly with status 0 (tigerbug.ros.early)."""
from tigerbug.ros.early import exit_cleanly_while_importing as _exit_cleanly_while_importing

_exit_cleanly_while_importing(__name__)
