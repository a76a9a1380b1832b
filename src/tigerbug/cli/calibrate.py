"""`tigerbug calibrate`: interactive servo calibration on the real SSC-32, one servo at a time.

    tigerbug calibrate --port /dev/ttyUSB0 [--calibration IN.yaml] [-o calibration.yaml]

Put the robot on a stand, legs free. Only the selected servo is ever driven (every other channel
stays as it is: off after power-on); it moves slowly (T of ``MOVE_MS``) to each pulse. Commands,
one per line:

    +  -  [N]       nudge the pulse by N us (default: the step), e.g. "+", "- 25"
    step N          the nudge step in us (default 10)
    centre          this pulse is the joint's zero: the leg in its standing pose (servo angle 0;
                    hip radial, femur horizontal, tibia vertical: docs/model.md) -> centre_us
    min / max       this pulse is the joint's lowest / highest allowed pulse -> min_us / max_us
    dir             direction check: the servo goes to +0.2 rad; answer y if the joint turned the
                    positive way (REP-103, right hand about its axis), n flips ``direction``
    go ANGLE        move to ANGLE rad with the calibration being made (a check)
    next / prev / joint NAME    another servo (the one left is powered off)
    show            this joint's values, old and new
    save            write the file (showing each value it replaces); the driver loads it with
                    -p calibration:=FILE
    off             power this servo off
    quit            leave (asks before losing unsaved changes; EOF: leave without saving)

Every change is validated by ``tigerbug.ssc32.calibration`` (limits, the standing and resting
poses inside the pulse range...): a refused change keeps the old value and says why.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, TextIO

from ..model import JOINT_NAMES
from ..ssc32 import protocol as p
from ..ssc32.calibration import Calibration, CalibrationError

MOVE_MS = 800                    # ms per move: slow, the leg is free
DIRECTION_TEST_RAD = 0.2
HELP = (__doc__ or '').split('one per line:', 1)[-1].split('Every change', 1)[0].rstrip()
FIELDS = ('centre_us', 'min_us', 'max_us', 'direction', 'offset_us')


@dataclass
class Session:
    """The calibration being made, ROS-free: what each command does to it and to the servo.
    ``send(bytes)`` writes a command line to the board."""
    calibration: Calibration
    send: Callable[[bytes], None]
    joint: str = JOINT_NAMES[0]
    pulse: int | None = None         # what the selected servo was last sent
    step: int = 10

    def __post_init__(self) -> None:
        self.original = self.calibration

    @property
    def j(self):
        return self.calibration.joint(self.joint)

    def move(self, pulse: int) -> str:
        pulse = int(pulse)
        if not p.PULSE_MIN_US <= pulse <= p.PULSE_MAX_US:
            return f'{pulse} us is outside the SSC-32 range {p.PULSE_MIN_US}..{p.PULSE_MAX_US}: not sent'
        self.send(p.group_move({self.j.channel: pulse}, time_ms=MOVE_MS))
        self.pulse = pulse
        return f'{self.joint} (channel {self.j.channel}): {pulse} us'

    def select(self, name: str) -> str:
        if name not in self.calibration:
            return f'no joint {name!r}; joints: {", ".join(JOINT_NAMES)}'
        msg = self.power_off() if self.pulse is not None else ''
        self.joint, self.pulse = name, None
        j = self.j
        return (msg + '\n' if msg else '') + (
            f'{name}: channel {j.channel}, centre {j.centre_us + j.offset_us:g} us, min {j.min_us}, '
            f'max {j.max_us}, direction {j.direction:+d}; "centre" moves nothing: type "go 0" or +/- to start')

    def power_off(self) -> str:
        self.send(p.power_off([self.j.channel]))
        self.pulse = None
        return f'{self.joint} (channel {self.j.channel}) off'

    def _change(self, **fields) -> str:
        try:
            self.calibration = self.calibration.with_joint(self.joint, **fields)
        except CalibrationError as exc:
            return f'refused: {exc}'
        return ', '.join(f'{k} {v}' for k, v in fields.items()) + f' for {self.joint}'

    def command(self, line: str) -> str:
        """One line typed; returns what to print."""
        words = line.split()
        if not words:
            return ''
        cmd, args = words[0].lower(), words[1:]
        try:
            if cmd in ('+', '-'):
                n = int(args[0]) if args else self.step
                base = self.pulse if self.pulse is not None else self.j.to_pulse(0.0)
                return self.move(base + (n if cmd == '+' else -n))
            if cmd == 'step':
                self.step = max(1, int(args[0]))
                return f'step {self.step} us'
            if cmd == 'go':
                return self.move(self.j.to_pulse(float(args[0])))
            if cmd in ('centre', 'center', 'min', 'max'):
                if self.pulse is None:
                    return 'move the servo first (+, -, go)'
                if cmd in ('centre', 'center'):
                    return self._change(centre_us=self.pulse, offset_us=0)
                return self._change(**{f'{cmd}_us': self.pulse})
            if cmd == 'dir':
                return self.move(self.j.to_pulse(DIRECTION_TEST_RAD)) + (
                    f'\nat +{DIRECTION_TEST_RAD} rad: did {self.joint} turn the positive way? (y / n)')
            if cmd in ('y', 'yes'):
                return 'direction kept'
            if cmd in ('n', 'no'):
                return self._change(direction=-self.j.direction) + ' (flipped)'
            if cmd in ('next', 'prev'):
                i = JOINT_NAMES.index(self.joint) + (1 if cmd == 'next' else -1)
                return self.select(JOINT_NAMES[i % len(JOINT_NAMES)])
            if cmd == 'joint':
                return self.select(args[0])
            if cmd == 'off':
                return self.power_off()
            if cmd == 'show':
                return self.show()
            if cmd in ('help', '?'):
                return HELP
        except (IndexError, ValueError) as exc:
            return f'{line.strip()!r}: {exc or "an argument is missing"}'
        return f'unknown command {cmd!r} (+ - step centre min max dir go next prev joint show save off quit)'

    def show(self) -> str:
        old, new = self.original.joint(self.joint), self.j
        return '; '.join(f'{f} {getattr(new, f)}' + (f' (was {getattr(old, f)})' if getattr(old, f) != getattr(new, f)
                                                      else '') for f in FIELDS)

    def replaced(self) -> list[str]:
        """What saving replaces: 'joint: field old -> new' for every change."""
        out = []
        for name in JOINT_NAMES:
            old, new = self.original.joint(name), self.calibration.joint(name)
            for f in FIELDS:
                if getattr(old, f) != getattr(new, f):
                    out.append(f'{name}: {f} {getattr(old, f)} -> {getattr(new, f)}')
        return out

    def save(self, path: Path) -> str:
        lines = self.replaced()
        text = self.calibration.to_yaml()
        Calibration.loads(text, str(path))             # what the driver will read back, checked
        tmp = path.with_name(path.name + '.tmp')
        tmp.write_text(text)
        tmp.replace(path)
        self.original = self.calibration
        return (f'wrote {path}' + (': replaced\n  ' + '\n  '.join(lines) if lines else ' (no value changed)')
                + f'\nthe driver loads it with: -p calibration:={path}')


def run(port: str, output: str, calibration: str | None = None, baud: int = 115200,
        stdin: TextIO | None = None, stdout: TextIO | None = None) -> int:
    from ..ssc32.link import LinkError, Ssc32Link
    stdin, stdout = stdin or sys.stdin, stdout or sys.stdout

    def say(text: str) -> None:
        if text:
            print(text, file=stdout, flush=True)
    try:
        cal = Calibration.load(calibration) if calibration else _shipped()
    except (CalibrationError, OSError) as exc:
        say(f'tigerbug calibrate: cannot load the calibration: {exc}')
        return 1
    link = Ssc32Link(port, baud)
    try:
        version = link.open()
    except LinkError as exc:
        say(f'tigerbug calibrate: {exc}')
        return 1
    out = Path(output)
    session = Session(cal, link.write)
    say(f'SSC-32 on {port}: {version}; calibration from {cal.source or "the thesis values"}; writing {out}')
    say('Put the robot on a stand with its legs free: only the selected servo moves, slowly.')
    say(session.select(session.joint))
    try:
        while True:
            print(f'{session.joint}> ', end='', file=stdout, flush=True)
            line = stdin.readline()
            if not line:
                say('\nend of input: ' + ('unsaved changes dropped' if session.replaced() else 'nothing to save'))
                break
            cmd = line.strip().lower()
            if cmd in ('quit', 'q', 'exit'):
                if session.replaced():
                    print('unsaved changes: save them? (y / n) ', end='', file=stdout, flush=True)
                    if stdin.readline().strip().lower() in ('y', 'yes'):
                        say(session.save(out))
                break
            if cmd == 'save':
                try:
                    say(session.save(out))
                except (CalibrationError, OSError) as exc:
                    say(f'not saved: {exc}')
                continue
            try:
                say(session.command(line))
            except LinkError as exc:
                say(f'the board: {exc}')
                return 1
    finally:
        try:
            if session.pulse is not None:
                session.power_off()
        except LinkError:
            pass
        link.close()
    return 0


def _shipped() -> Calibration:
    from ..ros.ament import ExecutableNotFound, share_directory
    try:
        path = share_directory('tigerbug_driver') / 'config' / 'calibration.yaml'
        if path.is_file():
            return Calibration.load(path)
    except ExecutableNotFound:
        pass
    return Calibration.default()


__all__ = ['Session', 'run']
