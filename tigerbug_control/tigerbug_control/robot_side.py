"""robot_side: the robot-side nodes (ssc32_driver, posture_controller, gait_controller) as nodes of
one process, what `tigerbug up --one-process` runs (docs/interface.md): one interpreter and one DDS
participant instead of three, for a small robot computer.

    robot_side --node ssc32_driver [--ros-args ...] --node posture_controller [--ros-args ...]
               --node gait_controller [--ros-args ...]

Each ``--node NAME`` is followed by that node's own arguments, exactly as its own process would get
them (`ros2 run PKG NAME --ros-args ...`: namespace, remaps, parameter files and -p), and given
to it alone. Each node is built and spun on a thread of its own, named after it (its CPU time is
/proc/<pid>/task/<tid>/stat's; the driver's serial thread carries its name too), built in the
order given and stopped in the reverse order (the driver, its on_exit, last). A node that refuses
to start (a rival controller, a bad calibration or parameter) stops the process with its own
message and exit status.
"""
from __future__ import annotations

import sys
from typing import Sequence

from tigerbug.ros.main import Part, run_nodes
from tigerbug_control.gait_controller import GaitController, RivalController
from tigerbug_control.posture_controller import PostureControllerNode
from tigerbug_driver.ssc32_driver import REFUSALS, Ssc32DriverNode


def _driver(cli_args: Sequence[str]) -> Part:
    return Part('ssc32_driver', Ssc32DriverNode, cli_args, on_shutdown=_driver_shutdown, refused=REFUSALS)


def _driver_shutdown(node) -> None:
    node.shutdown()


def _posture(cli_args: Sequence[str]) -> Part:
    return Part('posture_controller', PostureControllerNode, cli_args)


def _gait(cli_args: Sequence[str]) -> Part:
    # the message and status of gait_controller's own main
    return Part('gait_controller', GaitController, cli_args, refused=[(RivalController, 'refusing to start')],
                refused_status=2)


#: the nodes this process can run, by name
NODES = {'ssc32_driver': _driver, 'posture_controller': _posture, 'gait_controller': _gait}


def parse(argv: Sequence[str]) -> list[tuple[str, list[str]]]:
    """(node name, its arguments) for each ``--node NAME ARGS...`` of ``argv``; ValueError if
    something else comes first, a name is unknown or given twice, or there is none."""
    groups: list[tuple[str, list[str]]] = []
    rest = list(argv)
    while rest:
        if rest[0] != '--node' or len(rest) < 2:
            raise ValueError(f'expected --node NAME, got {" ".join(rest[:2])!r}')
        name, rest = rest[1], rest[2:]
        if name not in NODES:
            raise ValueError(f'unknown node {name!r} (one of {", ".join(NODES)})')
        if name in (n for n, _ in groups):
            raise ValueError(f'node {name} given twice')
        end = rest.index('--node') if '--node' in rest else len(rest)
        groups.append((name, rest[:end]))
        rest = rest[end:]
    if not groups:
        raise ValueError('no --node given')
    return groups


def main(args=None) -> int:
    argv = sys.argv if args is None else list(args)
    try:
        groups = parse(argv[1:])
    except ValueError as exc:
        print(f'robot_side: {exc}\nusage: robot_side --node NAME [--ros-args ...] ... '
              f'(NAME: {", ".join(NODES)})', file=sys.stderr)
        return 2
    return run_nodes([NODES[name](cli) for name, cli in groups], program='robot_side')


if __name__ == '__main__':
    sys.exit(main())
