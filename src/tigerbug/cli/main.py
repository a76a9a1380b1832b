"""The `tigerbug` command: start the node graph, run one node, record, report, demo.

    tigerbug up [--sim [--physics mujoco|kinematic] [--terrain PRESET|FILE] | --port /dev/ttyUSB0]
                [--gait tripod|ripple|wave|free] [--teleop]
                [--params FILE] [--namespace NS] [--record DIR] [-p [NODE:]NAME:=VALUE ...]
                [--localhost | --peers HOST,...] [--one-process]
    tigerbug run PKG EXE [args ...]
    tigerbug record DIR [topics ...] [--storage mcap|sqlite3]
    tigerbug report BAG [-o DIR]
    tigerbug demo [--short] [-o DIR]
    tigerbug experiment table3|table4|walks|priority|all [-o DIR] [--physics kinematic,mujoco]
    tigerbug course [-o DIR] [--workers N] [--seeds 10] [--distance 2.0] [--terrains LIST] [--gaits LIST] [--quick] [--walk-on]
    tigerbug tune [-o DIR | --resume DIR] [--gait free|fixed] [--optimizer pso] [--scheduler tcp://HOST:8786] ...

Thin: argument parsing only; the work is in tigerbug.cli.supervisor, .record, .report and .demo.
"""
from __future__ import annotations

import argparse
import os
import sys

from ..gait import gait_names
from ..ros.ament import ExecutableNotFound, find_executable


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='tigerbug', description='Run the TigerBug hexapod node graph.')
    sub = p.add_subparsers(dest='command', metavar='COMMAND', required=True)

    up = sub.add_parser('up', help='start the node graph (each node its own process, as `ros2 run` starts it)',
                        description='Start gait_controller, posture_controller and ssc32_driver '
                                    '(and virtual_tigerbug with --sim); Ctrl-C stops them all cleanly.')
    where = up.add_mutually_exclusive_group()
    where.add_argument('--sim', action='store_true', help='drive the virtual TigerBug (started too)')
    where.add_argument('--port', metavar='DEV', help='serial port of the SSC-32 (ssc32_driver `port`)')
    up.add_argument('--physics', choices=('mujoco', 'kinematic'),
                    help='with --sim: virtual_tigerbug `physics` (default: the node\'s, mujoco)')
    up.add_argument('--terrain', metavar='PRESET|FILE',
                    help='with --sim: virtual_tigerbug `terrain`: flat, slope, steps, rubble, gap, ramp '
                         '(sized with -p virtual_tigerbug:terrain_height:=... etc.) or a terrain YAML file')
    up.add_argument('--gait', choices=gait_names(),
                    help='gait_controller `gait` (default: the node\'s, tripod)')
    up.add_argument('--teleop', action='store_true',
                    help='run teleop_keyboard in this terminal (the other nodes in the background)')
    up.add_argument('--params', metavar='FILE', help='ROS parameter file passed to every node (--params-file); '
                    'plain node-name keys (gait_controller:) apply under --namespace too; keys that match '
                    'no node are reported')
    up.add_argument('-r', '--remap', action='append', default=[], metavar='[NODE:]FROM:=TO',
                    help='a remapping passed to every node (-r), e.g. -r cmd_vel:=/nav/cmd_vel')
    up.add_argument('--namespace', metavar='NS', help='namespace of every node and topic (-r __ns:=/NS)')
    up.add_argument('--record', metavar='DIR', help='also record the graph\'s topics to the bag DIR')
    up.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap', help='bag storage of --record')
    up.add_argument('--on-exit', choices=('hold', 'relax'),
                    help='what the servos do when the graph stops (ssc32_driver `on_exit`; default: hold)')
    up.add_argument('-p', '--param', action='append', default=[], metavar='[NODE:]NAME:=VALUE',
                    help='a node parameter (every node without NODE:), e.g. -p gait_controller:rate_hz:=50')
    up.add_argument('--max-restarts', type=int, default=5, metavar='N',
                    help='give up on a node after N quick crashes in a row (default 5)')
    up.add_argument('--grace', type=float, default=5.0, metavar='S',
                    help='seconds a node has to exit after Ctrl-C before SIGTERM, then SIGKILL (default 5)')
    up.add_argument('--log', metavar='FILE', help='also write every output line to FILE (with --teleop the '
                                                   'background nodes write only there; default: a file next '
                                                   'to the virtual robot\'s port)')
    who = up.add_mutually_exclusive_group()
    who.add_argument('--localhost', action='store_true',
                     help='only this host can see and command the robot (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, '
                          'Fast DDS bound to 127.0.0.1)')
    who.add_argument('--peers', metavar='HOST,...',
                     help='discover only this host and these hosts (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, '
                          'ROS_STATIC_PEERS); default: the ROS environment\'s settings, printed at start')
    up.add_argument('--one-process', action='store_true',
                    help='run ssc32_driver, posture_controller and gait_controller as the nodes of one process '
                         '(tigerbug_control robot_side: less CPU on a small robot computer; a fault in one '
                         'restarts all three)')
    up.add_argument('--dry-run', action='store_true', help='print the commands instead of running them')

    run = sub.add_parser('run', help='run one executable the way `ros2 run PKG EXE` does')
    run.add_argument('package')
    run.add_argument('executable')
    run.add_argument('args', nargs=argparse.REMAINDER, help='arguments, e.g. --ros-args -p gait:=wave')

    rec = sub.add_parser('record', help='record topics to a rosbag2 bag (mcap or sqlite3)')
    rec.add_argument('bag', metavar='DIR', help='the bag directory to create (must not exist)')
    rec.add_argument('topics', nargs='*', metavar='TOPIC',
                     help='topics (NAME or NAME:pkg/msg/Type); default: every topic of the TigerBug graph, see docs/interface.md')
    rec.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    rec.add_argument('--namespace', metavar='NS', help='resolve relative topic names in NS')
    rec.add_argument('--duration', type=float, metavar='S', help='stop after S seconds')

    rep = sub.add_parser('report', help='plots and a summary of a recorded walk')
    rep.add_argument('bag', metavar='BAG')
    rep.add_argument('-o', '--output', metavar='DIR', help='output directory (default: BAG-report)')

    demo = sub.add_parser('demo', help='walk the virtual TigerBug over a scripted course, record, report')
    demo.add_argument('-o', '--output', metavar='DIR', help='where the bag and the report go '
                                                              '(default: ./tigerbug-demo-<time>)')
    demo.add_argument('--short', action='store_true', help='a shortened course (for the test suite)')
    demo.add_argument('--gait', choices=gait_names(), default='free')
    demo.add_argument('--quiet', action='store_true', help='no progress line')

    exp = sub.add_parser('experiment', help="the thesis' chapter 5 experiments beside its numbers (a report)",
                         description="Tables 3 and 4, the walks of 5.2 and leg prioritisation (6.3.4) on the "
                                     "virtual TigerBugs, with the default rules and the thesis preset; writes "
                                     "report.md, results.json and PNG figures.")
    exp.add_argument('what', choices=('table3', 'table4', 'walks', 'priority', 'all'))
    exp.add_argument('-o', '--output', metavar='DIR', help='report directory (default: ./tigerbug-experiment-<time>)')
    exp.add_argument('--physics', default='kinematic,mujoco', metavar='LIST',
                     help='bodies, comma-separated: kinematic, mujoco (default: both)')
    exp.add_argument('--workers', type=int, default=1, metavar='N', help='walks in N processes (default 1)')
    exp.add_argument('--quick', action='store_true', help='a small version of each experiment (seconds)')
    exp.add_argument('--quiet', action='store_true', help='no progress lines')

    crs = sub.add_parser('course', help='the terrain course: every gait over flat, slope, steps, rubble, gap '
                                        '(MuJoCo; a report)',
                         description='Walks the fixed tripod, the fixed wave and the free gait over the '
                                     'terrain course of issue 12 on the MuJoCo TigerBug, with and without '
                                     'foot contact (random terrains '
                                     'with several seeds) and writes report.md, results.json and the free '
                                     'gait\'s gait diagram per terrain (PNG).')
    crs.add_argument('-o', '--output', metavar='DIR', help='report directory (default: ./tigerbug-course-<time>)')
    crs.add_argument('--workers', type=int, default=None, metavar='N', help='walks in N processes (default: every core)')
    crs.add_argument('--seeds', type=int, default=10, metavar='N', help='seeds of each random terrain (default 10)')
    crs.add_argument('--distance', type=float, default=2.0, metavar='M', help='m to cross (default 2.0)')
    crs.add_argument('--terrains', metavar='LIST', help='comma-separated: flat, slope10, step20, step40, rubble10, '
                                                        'rubble20, gap60 (default: all)')
    crs.add_argument('--gaits', metavar='LIST', help='comma-separated: tripod, wave, free, free+contact, free+contact-nofollow '
                                                     '(default: all)')
    crs.add_argument('--quick', action='store_true', help='flat and step20, tripod and free, one seed, 0.8 m (seconds)')
    crs.add_argument('--walk-on', action='store_true',
                     help='walk on past falls to the first tip-over (body down on its plate, upset, not standing again), '
                          'and report both fall rules')
    crs.add_argument('--quiet', action='store_true', help='no progress lines')

    cal = sub.add_parser('calibrate', help='calibrate the servos on the real SSC-32, one at a time (interactive)',
                         description='Interactive servo calibration on the board: nudge one servo\'s pulse, '
                                     'set its centre, min and max with the leg in known poses, check its '
                                     'direction; writes a calibration YAML that ssc32_driver loads, showing '
                                     'the values it replaced. Type "help" for the commands.')
    cal.add_argument('--port', required=True, metavar='DEV', help='serial port of the SSC-32')
    cal.add_argument('--baud', type=int, default=115200, help='baud rate of the board (default 115200)')
    cal.add_argument('--calibration', metavar='FILE', help='start from this calibration (default: the shipped one)')
    cal.add_argument('-o', '--output', metavar='FILE', default='calibration.yaml',
                     help='the calibration file to write (default: ./calibration.yaml)')
    from ..tune.cli import add_arguments as tune_arguments
    tune = sub.add_parser('tune', help='optimise gait parameters on the virtual TigerBug (PSO; local or Dask)',
                          description='Particle-swarm (or other nevergrad) optimisation of the gait '
                                      'parameters on the virtual TigerBug (thesis 6.3.2); writes a ROS '
                                      'parameter file and a report. Ctrl-C stops, --resume continues.')
    tune_arguments(tune)
    _describe(sub)
    return p


#: Examples shown by `tigerbug COMMAND --help` (every sub-command has some: a test checks it).
EXAMPLES = {
    'up': '''examples:
  tigerbug up --sim                                  the virtual robot, stands up; drive it on cmd_vel
  tigerbug up --sim --teleop                         ... with the keyboard teleop in this terminal
  tigerbug up --port /dev/ttyUSB0 --gait free        the real robot on its SSC-32
  tigerbug up --sim --namespace bug1 --params tigerbug_control/config/params.yaml
  tigerbug up --sim -r cmd_vel:=/nav/cmd_vel -p gait_controller:rate_hz:=40
  tigerbug up --sim --record walk_bag --dry-run      print the node commands only
  tigerbug up --port /dev/ttyUSB0 --one-process      the robot-side nodes in one process (a small computer)''',
    'run': '''examples:
  tigerbug run tigerbug_control gait_controller --ros-args -p gait:=wave
  tigerbug run tigerbug_teleop teleop_joy --ros-args -p mapping:=ps4''',
    'record': '''examples:
  tigerbug record walk_bag                           every topic of the graph (docs/interface.md)
  tigerbug record b gait_state odom --storage sqlite3
  tigerbug record b chatter:std_msgs/msg/String --duration 10
  tigerbug record b --namespace bug1                 /bug1/cmd_vel, /bug1/gait_state, ...
It warns of topics nobody publishes and exits 1 when it wrote no message.''',
    'calibrate': '''examples:
  tigerbug calibrate --port /dev/ttyUSB0 -o my_calibration.yaml
  tigerbug calibrate --port /dev/ttyUSB0 --calibration my_calibration.yaml -o my_calibration.yaml
  then: tigerbug up --port /dev/ttyUSB0 -p ssc32_driver:calibration:=$PWD/my_calibration.yaml''',
    'report': '''examples:
  tigerbug report walk_bag                           writes walk_bag-report/report.md and the figures
  tigerbug report walk_bag -o /tmp/walk''',
    'demo': '''examples:
  tigerbug demo                                      the whole course with the free gait
  tigerbug demo --short --gait tripod -o /tmp/demo''',
    'experiment': '''examples:
  tigerbug experiment table3 --quick -o /tmp/t3      Table 3, a short run
  tigerbug experiment all --physics kinematic,mujoco --workers 2''',
    'course': '''examples:
  tigerbug course -o course                          the whole course on every core (about 2 minutes)
  tigerbug course --terrains rubble10,gap60 --gaits free --seeds 3 -o /tmp/c''',
    'tune': '''examples:
  tigerbug tune -o tune_out --physics kinematic --swarm 30 --iterations 30
  tigerbug tune --resume tune_out                    continue a stopped study''',
}


def _describe(sub) -> None:
    """Every sub-command's --help: a description (its one-line help if it has none) and examples."""
    for name, parser in sub.choices.items():
        if not parser.description:
            help_text = next((a.help for a in sub._choices_actions if a.dest == name), '')
            parser.description = (help_text[:1].upper() + help_text[1:] + '.') if help_text else None
        parser.epilog = EXAMPLES.get(name, parser.epilog)
        parser.formatter_class = argparse.RawDescriptionHelpFormatter


def _split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        return argv[:i], argv[i:]
    return argv, []


_EARLY: dict = {'signal': None, 'supervisor': None}


def _early_stop(signum, _frame) -> None:
    """Ctrl-C / SIGTERM before the supervisor runs (imports, building the graph): remember it (and
    pass it on once a supervisor exists) instead of a KeyboardInterrupt traceback."""
    import signal
    _EARLY['signal'] = signal.Signals(signum).name
    if _EARLY['supervisor'] is not None:
        _EARLY['supervisor'].request_stop(_EARLY['signal'])


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['up']:
        import signal
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, _early_stop)
        from . import EARLY_SIGNALS         # any that came while this module was imported
        if EARLY_SIGNALS:
            _EARLY['signal'] = signal.Signals(EARLY_SIGNALS[0]).name
    # `tigerbug run` passes everything after EXE through untouched (--ros-args included).
    if argv[:1] == ['run'] and len(argv) >= 3:
        return cmd_run(argv[1], argv[2], argv[3:])
    ros_args: list[str] = []
    if argv[:1] == ['record']:
        argv, ros_args = _split_ros_args(argv)
    args = _parser().parse_args(argv)
    if args.command == 'up':
        return cmd_up(args)
    if args.command == 'run':
        return cmd_run(args.package, args.executable, args.args)
    if args.command == 'record':
        from .record import main as record_main
        return record_main(args.bag, args.topics, storage=args.storage, namespace=args.namespace,
                           duration=args.duration, ros_args=ros_args)
    if args.command == 'calibrate':
        from .calibrate import run as calibrate_run
        return calibrate_run(args.port, args.output, calibration=args.calibration, baud=args.baud)
    if args.command == 'report':
        from .report import main as report_main
        return report_main(args.bag, args.output)
    if args.command == 'experiment':
        from .experiment import main as experiment_main
        return experiment_main(args.what, args.output, args.physics, args.quick, args.workers,
                               progress=not args.quiet)
    if args.command == 'course':
        from .course import main as course_main
        return course_main(args.output, args.workers, args.seeds, args.distance, args.terrains, args.gaits,
                           args.quick, progress=not args.quiet, walk_on=args.walk_on)
    if args.command == 'demo':
        from .demo import main as demo_main
        return demo_main(output=args.output, short=args.short, gait=args.gait, progress=not args.quiet)
    if args.command == 'tune':
        from ..tune.cli import run as tune_run
        return tune_run(args)
    return 2


def cmd_up(args) -> int:
    import tempfile
    from .supervisor import Supervisor, tigerbug_graph

    def refuse(message: str) -> int:
        print(f'tigerbug up: {message}', file=sys.stderr)
        return 1
    if (args.physics or args.terrain) and not args.sim:
        return refuse('--physics and --terrain choose the virtual robot: they need --sim')
    if args.params and not os.path.isfile(args.params):
        return refuse(f'no parameter file {args.params}')
    if args.record and os.path.exists(args.record):
        return refuse(f'{args.record} exists already; a bag needs a new directory')
    if args.teleop and not args.dry_run and not (sys.stdin.isatty() and sys.stdout.isatty()):
        return refuse('--teleop needs a terminal (it reads the keyboard): start it from one, or run '
                      '`tigerbug up` here and `tigerbug run tigerbug_teleop teleop_keyboard` in a terminal')
    from . import discovery
    peers = None
    if args.peers is not None:
        try:
            peers = discovery.parse_peers(args.peers)
        except ValueError as exc:
            return refuse(str(exc))
    workdir = tempfile.mkdtemp(prefix='tigerbug-')
    generated = ('params.yaml', 'robot_state_publisher.yaml')
    try:
        env = dict(os.environ)
        try:
            if args.localhost:
                env = discovery.localhost_env(env, workdir)
            elif peers is not None:
                env = discovery.peers_env(env, peers)
        except ValueError as exc:
            return refuse(str(exc))
        try:
            specs = tigerbug_graph(sim=args.sim, port=args.port, gait=args.gait, teleop=args.teleop,
                                   params_file=args.params, namespace=args.namespace, record=args.record,
                                   params=args.param, record_storage=args.storage, workdir=workdir,
                                   on_exit=args.on_exit, remaps=args.remap, physics=args.physics,
                                   terrain=args.terrain, one_process=args.one_process)
        except (ExecutableNotFound, ValueError) as exc:
            return refuse(str(exc))
        # (with --dry-run on stderr: stdout stays the command lines)
        says = sys.stderr if args.dry_run else sys.stdout
        print(f'[tigerbug] {discovery.describe(env)}', file=says, flush=True)
        if args.localhost and discovery.rmw_note(env):
            print(f'[tigerbug] warning: {discovery.rmw_note(env)}', file=says, flush=True)
        if args.dry_run:
            import shlex
            for spec in specs:
                print(f'{spec.name}: {shlex.join(spec.command)}')
            return 0
        log_path = args.log or (os.path.join(workdir, 'nodes.log') if args.teleop else None)
        log = open(log_path, 'a', buffering=1) if log_path else None
        try:
            sup = Supervisor(specs, env=env, max_restarts=args.max_restarts, grace=args.grace, log=log)
            _EARLY['supervisor'] = sup
            if _EARLY['signal'] is not None:
                sup.say(f'{_EARLY["signal"]} before the graph started: nothing to stop')
                return 0
            return sup.run()
        finally:
            if log is not None:
                log.close()
    finally:
        for name in (*(generated if not args.dry_run else ()), discovery.PROFILE_NAME):  # a dry run's commands name them
            try:
                os.unlink(os.path.join(workdir, name))
            except OSError:
                pass
        try:
            os.rmdir(workdir)          # only if empty (a log stays)
        except OSError:
            pass


def cmd_run(package: str, executable: str, args: list[str]) -> int:
    """Like `ros2 run`: find ``<prefix>/lib/PKG/EXE`` on AMENT_PREFIX_PATH and exec it."""
    try:
        path = find_executable(package, executable)
    except ExecutableNotFound as exc:
        print(f'tigerbug run: {exc}', file=sys.stderr)
        return 1
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(str(path), [str(path), *args])
    return 0  # pragma: no cover - execv does not return


if __name__ == '__main__':
    sys.exit(main())
