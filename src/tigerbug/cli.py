"""The `tigerbug` command (skeleton; sub-commands grow as the nodes land)."""
import sys


def main(argv=None):
    print('tigerbug: no sub-command yet', file=sys.stderr)
    return 2
