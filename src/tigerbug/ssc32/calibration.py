"""Joint angle <-> SSC-32 pulse width: Equation B1, Tables B1/B2 and the Table 1 joint limits.

    pulse_us = centre_us + offset_us + direction * pwm_per_rad * angle      (Eq. B1, plus trim)

with ``angle`` first clamped to the joint's limits (Table 1) and the pulse then clamped to the
servo's min..max (Table B2). Rounding to whole microseconds never steps past a limit: the pulse is
the nearest one whose angle (the inverse of Eq. B1) is inside the limits (a knee at its 0.785 rad
limit goes out as 1694 us = 0.7819 rad, not 1695 us = 0.7854 rad). ``direction`` (+1/-1) and ``offset_us`` are for re-calibration (a servo
mounted the other way, a horn a few degrees off); the thesis values are +1 and 0.

The calibration lives in a YAML file (the shipped default: tigerbug_driver/config/calibration.yaml):

    pwm_per_rad: 286.48                # Eq. B1 slope, us/rad (a joint may override it)
    joints:
      leg1_hip: {channel: 0, centre_us: 1500, min_us: 1050, max_us: 1950, direction: 1, offset_us: 0}
      ...                              # all 18 joints; optional per joint: min_rad, max_rad, pwm_per_rad

A broken file is refused with ``CalibrationError`` naming the file, the line and the problem. Besides
types and ranges that includes values that would drive a servo unsafely: ``pwm_per_rad`` outside
PWM_PER_RAD_RANGE (us/rad), joint limits (``min_rad``/``max_rad``) wider than Table 1 (narrower is
fine), and limits or pulse ranges that exclude the standing pose (every servo at its centre, 0 rad)
or the default resting pose (the first pose the gait controller sends).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Iterable, Mapping, TypeGuard

import numpy as np
import yaml

from ..model import JOINT_NAMES, JOINTS, STANDING_ANGLES, TIGERBUG, RobotModel
from .protocol import CHANNELS, PULSE_HIGH, PULSE_MAX_US, PULSE_MIN_US, PULSE_OFF


class CalibrationError(ValueError):
    """A calibration that must not drive servos; ``line`` is 1-based (None if not from a file)."""

    def __init__(self, problem: str, source: str | None = None, line: int | None = None):
        self.problem = problem
        self.source = source
        self.line = line
        where = ''
        if source is not None:
            where = f'{source}:{line}: ' if line is not None else f'{source}: '
        elif line is not None:
            where = f'line {line}: '
        super().__init__(where + problem)


@dataclass(frozen=True)
class JointCalibration:
    """One joint's servo: SSC-32 pin (Table B1), pulse widths (Table B2), limits (Table 1)."""
    name: str
    channel: int
    centre_us: int
    min_us: int
    max_us: int
    lower_rad: float
    upper_rad: float
    pwm_per_rad: float
    direction: int = 1
    offset_us: float = 0.0

    def _exact(self, angle: float) -> float:
        # Eq. B1 with trim, unrounded: the one place it is written joint by joint
        return self.centre_us + self.offset_us + self.direction * self.pwm_per_rad * angle

    def pulse_range(self) -> tuple[int, int]:
        """The whole-microsecond pulses whose angles are inside the limits and min_us..max_us."""
        return self._pulse_range

    @functools.cached_property
    def _pulse_range(self) -> tuple[int, int]:      # computed once: to_pulse runs 900 times a second
        a, b = sorted((self._exact(self.lower_rad), self._exact(self.upper_rad)))
        lo = max(math.ceil(a - 1e-9), self.min_us)      # 1e-9 us: a limit exactly on a whole us
        hi = min(math.floor(b + 1e-9), self.max_us)
        return int(lo), int(hi)

    def to_pulse(self, angle: float) -> int:
        """Eq. B1 with trim, clamped to the joint limits and then to min_us..max_us; rounded to
        whole microseconds (half up) without stepping past a limit."""
        a = min(max(float(angle), self.lower_rad), self.upper_rad)
        pw = math.floor(self._exact(a) + 0.5)
        lo, hi = self._pulse_range
        return int(min(max(pw, lo), hi))

    def to_angle(self, pulse_us: float) -> float:
        """Inverse of Eq. B1: the angle a pulse width stands for (NaN for 0 = off or held high)."""
        if pulse_us == PULSE_OFF or pulse_us >= PULSE_HIGH or not math.isfinite(pulse_us):
            return math.nan
        return (pulse_us - self.centre_us - self.offset_us) / (self.direction * self.pwm_per_rad)

    def clamps(self, angle: float) -> bool:
        """True when ``to_pulse(angle)`` is not Eq. B1 of ``angle`` itself (a limit bit)."""
        if not self.lower_rad <= angle <= self.upper_rad:
            return True
        return not self.min_us <= self._exact(angle) <= self.max_us


@dataclass(frozen=True, eq=False)
class PulseTable:
    """Eq. B1 and its inverse for many joints at once: arrays in one joint order
    (``Calibration.pulses`` and ``angles_from_widths``: virtual_tigerbug reads the emulator's 18
    servos this way every cycle). The same arithmetic in the same order as ``JointCalibration``'s
    ``to_pulse`` and ``to_angle`` joint by joint, so the results equal theirs bit for
    bit (tested); only the per-joint Python calls are gone."""
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    centre_us: np.ndarray       # int
    offset_us: np.ndarray
    base_us: np.ndarray         # centre_us + offset_us
    slope: np.ndarray           # direction * pwm_per_rad, us/rad
    lo: np.ndarray              # pulse_range(), int
    hi: np.ndarray

    @classmethod
    def of(cls, joints: Iterable[JointCalibration]) -> 'PulseTable':
        js = list(joints)

        def col(f, dtype=float):
            return np.array([f(j) for j in js], dtype=dtype)
        return cls(col(lambda j: j.lower_rad), col(lambda j: j.upper_rad),
                   col(lambda j: j.centre_us, np.int64), col(lambda j: j.offset_us),
                   col(lambda j: j.centre_us + j.offset_us), col(lambda j: j.direction * j.pwm_per_rad),
                   col(lambda j: j.pulse_range()[0], np.int64), col(lambda j: j.pulse_range()[1], np.int64))

    def to_pulses(self, angles) -> np.ndarray:
        """Finite angles (one per joint) -> integer pulse widths (``JointCalibration.to_pulse``);
        a ValueError for a NaN or infinite angle."""
        a = np.asarray(angles, dtype=float)
        if not np.isfinite(a).all():
            raise ValueError(f'angles must be finite to become pulse widths, got {a.tolist()}')
        a = np.minimum(np.maximum(a, self.lower_rad), self.upper_rad)
        pw = np.floor(self.base_us + self.slope * a + 0.5)                # Eq. B1, half up
        return np.minimum(np.maximum(pw, self.lo), self.hi).astype(np.int64)

    def to_angles(self, pulses) -> np.ndarray:
        """Pulse widths -> angles, NaN for 0 = off or held high (``JointCalibration.to_angle``)."""
        pw = np.asarray(pulses)
        off = (pw == PULSE_OFF) | (pw >= PULSE_HIGH) | ~np.isfinite(pw)
        return np.where(off, math.nan, (pw - self.centre_us - self.offset_us) / self.slope)   # Eq. B1 inverted


# ----------------------------------------------------------------------------------------------
# validation shared by the YAML loader (which adds line numbers) and the constructor

_REQUIRED = ('channel', 'centre_us', 'min_us', 'max_us')
_OPTIONAL = ('direction', 'offset_us', 'min_rad', 'max_rad', 'pwm_per_rad')
_TOP_KEYS = ('pwm_per_rad', 'joints')
#: Plausible Eq. B1 slopes (us/rad): RC servos turn 90..180 degrees over 1000 us (318..637 us/rad);
#: the thesis' 286.48 is 180 degrees over 900 us. Outside this range a servo barely moves or jumps.
PWM_PER_RAD_RANGE = (100.0, 2000.0)
_LIMIT_TOL = 1e-9


def _resting_angles() -> tuple[float, float, float]:
    """hip, knee, ankle of the default resting pose (the first pose the gait controller sends)."""
    from ..kinematics import inverse_kinematics
    from ..workspace import resting_feet
    ik = inverse_kinematics(resting_feet(0.04, TIGERBUG), TIGERBUG)    # ControllerConfig default
    hip, knee, ankle = (float(a) for a in ik.angles[0])
    return hip, knee, ankle


def _is_int(v: object) -> TypeGuard[int]:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: object) -> TypeGuard[float]:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) and math.isfinite(v)


def _field_problems(fields: Mapping[str, object]) -> list[tuple[str, str]]:
    """(key, problem) for each bad value of one joint's fields (types and ranges, not cross-joint)."""
    out = []
    ch = fields.get('channel')
    if ch is not None and not (_is_int(ch) and 0 <= ch < CHANNELS):
        out.append(('channel', f'channel must be an integer 0..{CHANNELS - 1}, got {ch!r}'))
    for key in ('centre_us', 'min_us', 'max_us'):
        v = fields.get(key)
        if v is not None and not (_is_int(v) and PULSE_MIN_US <= v <= PULSE_MAX_US):
            out.append((key, f'{key} must be an integer {PULSE_MIN_US}..{PULSE_MAX_US} us, got {v!r}'))
    lo, hi, c = fields.get('min_us'), fields.get('max_us'), fields.get('centre_us')
    if not out and _is_int(lo) and _is_int(hi) and lo >= hi:
        out.append(('max_us', f'max_us {hi} must be above min_us {lo}'))
    if not out and _is_int(lo) and _is_int(hi) and _is_int(c) and not lo <= c <= hi:
        out.append(('centre_us', f'centre_us {c} is outside min_us..max_us ({lo}..{hi})'))
    d = fields.get('direction')
    if d is not None and not (_is_int(d) and d in (1, -1)):
        out.append(('direction', f'direction must be 1 or -1, got {d!r}'))
    off = fields.get('offset_us')
    if off is not None and not _is_number(off):
        out.append(('offset_us', f'offset_us must be a number of microseconds, got {off!r}'))
    elif not out and off is not None and _is_int(lo) and _is_int(hi) and _is_int(c) \
            and not lo <= c + off <= hi:
        out.append(('offset_us', f'centre_us + offset_us = {c + off} is outside min_us..max_us ({lo}..{hi})'))
    for key in ('min_rad', 'max_rad'):
        v = fields.get(key)
        if v is not None and not _is_number(v):
            out.append((key, f'{key} must be a number of radians, got {v!r}'))
    a, b = fields.get('min_rad'), fields.get('max_rad')
    if _is_number(a) and _is_number(b) and a >= b:
        out.append(('max_rad', f'max_rad {b} must be above min_rad {a}'))
    k = fields.get('pwm_per_rad')
    if k is not None:
        out += [('pwm_per_rad', r) for r in [_slope_problem(k)] if r]
    return out


def _slope_problem(k) -> str | None:
    lo, hi = PWM_PER_RAD_RANGE
    if not (_is_number(k) and lo <= k <= hi):
        return f'pwm_per_rad must be a number of us/rad in {lo:g}..{hi:g}, got {k!r}'
    return None


def _safety_problems(j: JointCalibration, model: RobotModel = TIGERBUG) -> list[tuple[str, str]]:
    """(key, problem) for a joint that is well-formed but would drive its servo unsafely: limits
    wider than Table 1, or limits / pulse range excluding the standing or the resting pose."""
    out = []
    lo, hi = _table1_limits(j.name, model)
    if j.lower_rad < lo - _LIMIT_TOL:
        out.append(('min_rad', f'min_rad {j.lower_rad:g} is beyond the Table 1 limit {lo:g} rad'))
    if j.upper_rad > hi + _LIMIT_TOL:
        out.append(('max_rad', f'max_rad {j.upper_rad:g} is beyond the Table 1 limit {hi:g} rad'))
    if out:
        return out
    kind = JOINTS.index(j.name.split('_', 1)[1])
    standing = float(STANDING_ANGLES[0, kind])
    for pose, angle in (('standing', standing), ('resting', _resting_angles()[kind])):
        if not j.lower_rad - _LIMIT_TOL <= angle <= j.upper_rad + _LIMIT_TOL:
            key = 'min_rad' if angle < j.lower_rad else 'max_rad'
            out.append((key, f'the {pose} pose ({angle:.4g} rad) is outside min_rad..max_rad '
                             f'({j.lower_rad:g}..{j.upper_rad:g})'))
            break
        exact = j._exact(angle)
        if not j.min_us <= exact <= j.max_us:
            key = 'min_us' if exact < j.min_us else 'max_us'
            out.append((key, f'the {pose} pose ({angle:.4g} rad = {exact:.0f} us) is outside '
                             f'min_us..max_us ({j.min_us}..{j.max_us})'))
            break
    return out


def _table1_limits(name: str, model: RobotModel) -> tuple[float, float]:
    lim = model.joint_limits[JOINTS.index(name.split('_', 1)[1])]
    return lim.lower, lim.upper


class Calibration:
    """The 18 joints' servo calibration. ``names`` is always in ``JOINT_NAMES`` order."""

    def __init__(self, joints: Iterable[JointCalibration], pwm_per_rad: float = TIGERBUG.pwm_per_rad,
                 source: str | None = None):
        problem = _slope_problem(pwm_per_rad)
        if problem:
            raise CalibrationError(problem, source)
        self.pwm_per_rad = float(pwm_per_rad)
        self.source = source
        by_name: dict[str, JointCalibration] = {}
        by_channel: dict[int, str] = {}
        for j in joints:
            if j.name not in JOINT_NAMES:
                raise CalibrationError(f'unknown joint {j.name!r}', source)
            if j.name in by_name:
                raise CalibrationError(f'joint {j.name} given twice', source)
            fields = dict(channel=j.channel, centre_us=j.centre_us, min_us=j.min_us, max_us=j.max_us,
                          direction=j.direction, offset_us=j.offset_us, min_rad=j.lower_rad,
                          max_rad=j.upper_rad, pwm_per_rad=j.pwm_per_rad)
            for _, problem in _field_problems(fields) + _safety_problems(j):
                raise CalibrationError(f'{j.name}: {problem}', source)
            if j.channel in by_channel:
                raise CalibrationError(
                    f'{j.name}: channel {j.channel} is already used by {by_channel[j.channel]}', source)
            by_name[j.name] = j
            by_channel[j.channel] = j.name
        missing = [n for n in JOINT_NAMES if n not in by_name]
        if missing:
            raise CalibrationError('missing joint(s): ' + ', '.join(missing), source)
        self._joints = {n: by_name[n] for n in JOINT_NAMES}
        self._index = {n: i for i, n in enumerate(JOINT_NAMES)}
        self.channels = tuple(self._joints[n].channel for n in JOINT_NAMES)   # JOINT_NAMES order
        self._joint_of_channel = {j.channel: j for j in self._joints.values()}
        self.table = PulseTable.of(self._joints.values())                  # JOINT_NAMES order

    # ---- construction ----
    @classmethod
    def from_model(cls, model: RobotModel = TIGERBUG) -> 'Calibration':
        """The thesis' values: Table B1 pins, Table B2 widths, Eq. B1 slope, Table 1 limits."""
        joints = []
        for leg, servos in model.servos.items():
            for jname, servo, lim in zip(JOINTS, servos, model.joint_limits):
                joints.append(JointCalibration(
                    name=f'leg{leg}_{jname}', channel=servo.channel, centre_us=servo.centre_us,
                    min_us=servo.min_us, max_us=servo.max_us, lower_rad=lim.lower, upper_rad=lim.upper,
                    pwm_per_rad=model.pwm_per_rad, direction=servo.direction,
                    offset_us=servo.offset_us))
        return cls(joints, model.pwm_per_rad, source='thesis Tables B1/B2, Eq. B1')

    @classmethod
    def default(cls) -> 'Calibration':
        return cls.from_model(TIGERBUG)

    @classmethod
    def load(cls, path: str | Path) -> 'Calibration':
        path = Path(path)
        try:
            text = path.read_text(encoding='utf-8')
        except (OSError, UnicodeDecodeError) as exc:
            raise CalibrationError(f'cannot read the calibration file: {exc}', str(path)) from exc
        return cls.loads(text, source=str(path))

    @classmethod
    def loads(cls, text: str, source: str = '<string>') -> 'Calibration':
        return _YamlReader(text, source).read()

    # ---- queries ----
    @property
    def names(self) -> tuple[str, ...]:
        return JOINT_NAMES

    def joint(self, name: str) -> JointCalibration:
        try:
            return self._joints[name]
        except KeyError:
            raise KeyError(f'unknown joint {name!r}') from None

    def __contains__(self, name: str) -> bool:
        return name in self._joints

    def index(self, name: str) -> int:
        """Position of ``name`` in JOINT_NAMES."""
        return self._index[name]

    def channel(self, name: str) -> int:
        return self.joint(name).channel

    def joint_on_channel(self, channel: int) -> JointCalibration | None:
        return self._joint_of_channel.get(channel)

    def to_pulse(self, name: str, angle: float) -> int:
        """Eq. B1: centre + offset + direction * pwm_per_rad * angle, clamped to the joint limits
        (Table 1) and to min_us..max_us (Table B2)."""
        return self.joint(name).to_pulse(angle)

    def to_angle(self, name: str, pulse_us: float) -> float:
        """Inverse of Eq. B1 (NaN for 0 = off)."""
        return self.joint(name).to_angle(pulse_us)

    def pulses(self, angles: Iterable[float]) -> np.ndarray:
        """(18,) angles in JOINT_NAMES order -> (18,) integer pulse widths."""
        return self.table.to_pulses(list(angles))

    def angles_from_widths(self, widths) -> np.ndarray:
        """(32,) pulse widths per channel (0 = off) -> (18,) angles in JOINT_NAMES order (NaN = off)."""
        w = np.asarray(widths, dtype=float)
        if w.shape != (CHANNELS,):
            raise ValueError(f'expected {CHANNELS} channel widths, got shape {w.shape}')
        return self.table.to_angles(w[list(self.channels)])

    def with_joint(self, name: str, **changes) -> 'Calibration':
        """A copy with one joint's fields changed (e.g. ``offset_us=12``), validated."""
        joints = [replace(j, **changes) if j.name == name else j for j in self._joints.values()]
        return Calibration(joints, self.pwm_per_rad, self.source)

    def __eq__(self, other) -> bool:
        return isinstance(other, Calibration) and self._joints == other._joints

    def __repr__(self) -> str:
        return f'Calibration({self.source or "custom"})'

    def to_yaml(self) -> str:
        """The calibration as a YAML file ``load`` reads back (one joint per line)."""
        lines = ['# TigerBug SSC-32 calibration (thesis Appendix B).',
                 '# Eq. B1: pulse_us = centre_us + offset_us + direction * pwm_per_rad * angle_rad,',
                 '# angle clamped to the joint limits (Table 1; override per joint with min_rad/max_rad),',
                 '# pulse clamped to min_us..max_us (Table B2). channel = SSC-32 pin (Table B1).',
                 f'pwm_per_rad: {self.pwm_per_rad:g}',
                 'joints:']
        for j in self._joints.values():
            extra = ''
            lo, hi = _table1_limits(j.name, TIGERBUG)
            if (j.lower_rad, j.upper_rad) != (lo, hi):
                extra += f', min_rad: {j.lower_rad:g}, max_rad: {j.upper_rad:g}'
            if j.pwm_per_rad != self.pwm_per_rad:
                extra += f', pwm_per_rad: {j.pwm_per_rad:g}'
            offset = int(j.offset_us) if float(j.offset_us).is_integer() else j.offset_us
            lines.append(f'  {j.name + ":":12s} {{channel: {j.channel:2d}, centre_us: {j.centre_us}, '
                         f'min_us: {j.min_us}, max_us: {j.max_us}, direction: {j.direction:2d}, '
                         f'offset_us: {offset}{extra}}}')
        return '\n'.join(lines) + '\n'


class _YamlReader:
    """Reads the YAML through PyYAML's node API, so every problem can name its line."""

    def __init__(self, text: str, source: str):
        self.text = text
        self.source = source

    def fail(self, problem: str, node=None, line: int | None = None):
        if node is not None:
            line = node.start_mark.line + 1
        raise CalibrationError(problem, self.source, line)

    def read(self) -> Calibration:
        loader = yaml.SafeLoader(self.text)
        try:
            try:
                root = loader.get_single_node()
            except yaml.MarkedYAMLError as exc:
                mark = exc.problem_mark or exc.context_mark
                self.fail(f'not valid YAML: {exc.problem or exc.context}',
                          line=mark.line + 1 if mark else None)
            except yaml.YAMLError as exc:
                self.fail(f'not valid YAML: {exc}')
            self.loader = loader
            return self._read_root(root)
        finally:
            loader.dispose()

    def value(self, node):
        if not isinstance(node, yaml.ScalarNode):
            self.fail('expected a single value here, got a ' +
                      ('mapping' if isinstance(node, yaml.MappingNode) else 'list'), node)
        try:
            return self.loader.construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            self.fail(f'bad value: {exc}', node)

    def mapping(self, node, what: str) -> list[tuple[str, Any, Any]]:
        """[(key, key_node, value_node)] of a mapping node; duplicate keys are an error."""
        if not isinstance(node, yaml.MappingNode):
            self.fail(f'{what} must be a mapping (key: value)', node)
        out: list[tuple[str, Any, Any]] = []
        seen: dict[str, int] = {}
        for knode, vnode in node.value:
            key = self.value(knode)
            if not isinstance(key, str):
                self.fail(f'{what}: key {key!r} must be a name', knode)
            if key in seen:
                self.fail(f'{what}: {key} given twice (first on line {seen[key]})', knode)
            seen[key] = knode.start_mark.line + 1
            out.append((key, knode, vnode))
        return out

    def _read_root(self, root) -> Calibration:
        if root is None:
            self.fail('the file is empty', line=1)
        top = self.mapping(root, 'the top level')
        keys = {k: (kn, vn) for k, kn, vn in top}
        for k, kn, _ in top:
            if k not in _TOP_KEYS:
                self.fail(f"unknown key '{k}' (expected: {', '.join(_TOP_KEYS)})", kn)
        pwm_per_rad = TIGERBUG.pwm_per_rad
        if 'pwm_per_rad' in keys:
            kn, vn = keys['pwm_per_rad']
            pwm_per_rad = self.value(vn)
            problem = _slope_problem(pwm_per_rad)
            if problem:
                self.fail(problem, vn)
            pwm_per_rad = float(pwm_per_rad)
        if 'joints' not in keys:
            self.fail("missing key 'joints' (the 18 joints' servos)", root)
        jkey, jnode = keys['joints']
        joints: list[JointCalibration] = []
        channel_user: dict[int, tuple[str, int]] = {}
        for name, knode, vnode in self.mapping(jnode, 'joints'):
            if name not in JOINT_NAMES:
                self.fail(f"unknown joint '{name}' (joints are leg1_hip .. leg6_ankle)", knode)
            fields, lines = {}, {}
            for key, fk, fv in self.mapping(vnode, name):
                if key not in _REQUIRED + _OPTIONAL:
                    self.fail(f"{name}: unknown key '{key}' (expected: {', '.join(_REQUIRED + _OPTIONAL)})", fk)
                fields[key] = self.value(fv)
                lines[key] = fv.start_mark.line + 1
            for key in _REQUIRED:
                if key not in fields:
                    self.fail(f"{name}: missing key '{key}'", vnode)
            for key, problem in _field_problems(fields):
                self.fail(f'{name}: {problem}', line=lines.get(key, vnode.start_mark.line + 1))
            ch = fields['channel']
            if ch in channel_user:
                other, other_line = channel_user[ch]
                self.fail(f'{name}: duplicate channel {ch}, already used by {other} (line {other_line})',
                          line=lines['channel'])
            channel_user[ch] = (name, lines['channel'])
            lo, hi = _table1_limits(name, TIGERBUG)
            joint = JointCalibration(
                name=name, channel=ch, centre_us=fields['centre_us'], min_us=fields['min_us'],
                max_us=fields['max_us'], lower_rad=float(fields.get('min_rad', lo)),
                upper_rad=float(fields.get('max_rad', hi)),
                pwm_per_rad=float(fields.get('pwm_per_rad', pwm_per_rad)),
                direction=fields.get('direction', 1), offset_us=float(fields.get('offset_us', 0.0)))
            for key, problem in _safety_problems(joint):
                self.fail(f'{name}: {problem}', line=lines.get(key, vnode.start_mark.line + 1))
            joints.append(joint)
        named = {j.name for j in joints}
        missing = [n for n in JOINT_NAMES if n not in named]
        if missing:
            self.fail('joints: missing ' + ', '.join(missing), jkey)
        return Calibration(joints, pwm_per_rad, source=self.source)
