"""Restrictedness of a leg (thesis 4.4): how little freedom a leg has left to move.

Per parameter (Equation 11, with the smoothing of Equation 12)::

    R_ik = exp(eps * (q_k - q_k,max))    for q_k >  (q_k,max + q_k,min) / 2
    R_ik = exp(-eps * (q_k - q_k,min))   for q_k <= (q_k,max + q_k,min) / 2
    eps  = -ln(smoothing) / dq_k         dq_k = (q_k,max - q_k,min) / 2

so R_ik is ``smoothing`` (0.1 in the thesis) at the centre of the parameter's range, 1 at either
limit, and keeps growing beyond it. (The thesis writes eps = ln(0.1)/dq; taken literally that
is negative and R would be 10 at the centre, so eps is its magnitude here, and dq is the half
range: that is what makes "a minimum value of 0.1 for any restrictedness parameter", 5.3.1.)

A leg's total (Equation 13) is R_i = sum_k s_k,m * R_ik with scale factors s_k,m.

The parameters are a table: each ``RestrictednessParameter`` is (name, minimum, maximum, how to read
its value for the six legs, how to scale it). Adding a sensor, e.g. a foot force R(f) (4.4.2,
6.2.2 point 3), is adding one entry; nothing else changes.

TigerBug's table (4.4.2, 5.3.1): the hip, knee and ankle servo angles against their Table 1
limits, and the Euclidean distances from the foot to the anterior and the posterior neighbour's
foot. Of the two distances only the one the leg is moving towards counts (4.4 after Eq. 13: the
one it moves away from gets s = 0), so a leg has four parameters and a minimum total of 0.4.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial
from typing import Callable, Mapping, Sequence

import numpy as np

from .kinematics import IKResult, foot_positions, inverse_kinematics
from .model import LEG_COUNT, STANDING_ANGLES, TIGERBUG, RobotModel

#: Index of each leg's anterior (k+1) and posterior (k-1) neighbour, 0-based (4.2.3).
ANTERIOR = np.array([(k + 1) % LEG_COUNT for k in range(LEG_COUNT)])
POSTERIOR = np.array([(k - 1) % LEG_COUNT for k in range(LEG_COUNT)])

DEFAULT_SMOOTHING = 0.1     # Eq. 12, "the model used exclusively during this research" (Fig. 14)


def parameter_restrictedness(q, q_min, q_max, smoothing: float = DEFAULT_SMOOTHING) -> np.ndarray:
    """Equations 11 and 12: restrictedness of one parameter, elementwise.

    ``smoothing`` in (0, 1) is the value inside ln() of Eq. 12 and R at the range's centre."""
    if not 0.0 < smoothing < 1.0:
        raise ValueError(f'smoothing must be in (0, 1), got {smoothing}')
    q = np.asarray(q, dtype=float)
    q_min = np.asarray(q_min, dtype=float)
    q_max = np.asarray(q_max, dtype=float)
    half = (q_max - q_min) / 2.0                         # dq_k of Eq. 12
    if np.any(half <= 0):
        raise ValueError('a restrictedness parameter needs maximum > minimum')
    eps = -math.log(smoothing) / half                    # Eq. 12 (magnitude)
    mid = (q_max + q_min) / 2.0
    # Eq. 11, both branches at once: q > centre: eps (q - q_max) = eps (|q - mid| - half);
    # q <= centre: -eps (q - q_min) = eps (|q - mid| - half).
    return np.exp(eps * (np.abs(q - mid) - half))


@dataclass
class LegReadings:
    """Everything a parameter may read, for all six legs (row k = leg k+1).

    ``motion`` is each foot's displacement in the body frame over the last cycle (stance: the
    ground moving under the body; swing: the swing's horizontal progress); it decides which
    neighbour a leg is moving towards. ``sensors`` holds any further inputs by name, e.g.
    ``sensors['foot_force']`` (6,) in newtons."""
    feet: np.ndarray                         # (6, 3) m, neutral body frame
    angles: np.ndarray                       # (6, 3) servo angles hip, knee, ankle (rad)
    motion: np.ndarray | None = None         # (6, 3) m
    modes: np.ndarray | None = None          # (6,) STANCE / SWING
    sensors: Mapping[str, np.ndarray] = field(default_factory=dict)
    cache: dict = field(default_factory=dict, repr=False)   # values shared by readers of one call


Reader = Callable[[LegReadings], np.ndarray]
Scaler = Callable[[LegReadings], np.ndarray]


_ONES = np.ones(LEG_COUNT)
_ONES.flags.writeable = False


def _ones(readings: LegReadings) -> np.ndarray:
    return _ONES


@dataclass(frozen=True)
class RestrictednessParameter:
    """One row of the parameter table: a named quantity with its limits (Eq. 11), how to read it
    for the six legs from ``LegReadings`` and its scale factor s_k,m of Eq. 13 (default 1)."""
    name: str
    minimum: float
    maximum: float
    read: Reader
    scale: Scaler = _ones

    def __post_init__(self):
        if not (math.isfinite(self.minimum) and math.isfinite(self.maximum)
                and self.maximum > self.minimum):
            raise ValueError(f'{self.name}: need finite minimum < maximum')


# ---- readers and scales of TigerBug's five parameters (4.4.2) ----

def _joint(index: int) -> Reader:
    def read(r: LegReadings) -> np.ndarray:
        return r.angles[:, index]
    return read


_NEIGHBOURS = np.stack([ANTERIOR, POSTERIOR])


def _neighbour_vectors(r: LegReadings) -> np.ndarray:
    """(2, 6, 3): from each foot to its anterior (row 0) and posterior (row 1) neighbour's foot,
    computed once per ``LegReadings`` (the distances and the approach rates share them)."""
    v = r.cache.get('neighbour_vectors')
    if v is None:
        v = r.cache['neighbour_vectors'] = r.feet[_NEIGHBOURS] - r.feet
    return v


def _neighbour_distances(r: LegReadings) -> np.ndarray:
    """(2, 6): the lengths of ``_neighbour_vectors``, both in one call, once per ``LegReadings``."""
    d = r.cache.get('neighbour_distances')
    if d is None:
        v = _neighbour_vectors(r)
        d = r.cache['neighbour_distances'] = np.sqrt(np.einsum('kij,kij->ki', v, v))
    return d


def _neighbour_distance(which: int) -> Reader:
    """Reader of the distance to the anterior (``which`` 0) or the posterior (1) neighbour."""
    def read(r: LegReadings) -> np.ndarray:
        return _neighbour_distances(r)[which]
    return read


def approach_rates(readings: LegReadings) -> tuple[np.ndarray, np.ndarray]:
    """How fast each foot's own motion closes in on its anterior and its posterior neighbour's foot
    (m per cycle, positive = moving towards): motion . unit(neighbour - foot), horizontally."""
    if readings.motion is None:
        z = np.zeros(LEG_COUNT)
        return z, z
    rates = _approach_rates(readings.motion, _neighbour_vectors(readings))
    return rates[0], rates[1]


def _approach_rates(motion: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """(2, 6): ``approach_rates`` from the motion (6, 3) and the ``_neighbour_vectors`` (2, 6, 3)."""
    m = motion[:, :2]
    to = vectors[..., :2]                                       # both neighbours at once
    dot = m * to                                                # motion . to, two terms
    return (dot[..., 0] + dot[..., 1]) / np.maximum(np.hypot(to[..., 0], to[..., 1]), 1e-9)


def _towards_anterior(rate_a: np.ndarray, rate_p: np.ndarray, tol: float) -> list[float]:
    """s_k,m of the anterior distance, leg by leg (``towards_scales``)."""
    return [1.0 if d > tol else 0.0 if d < -tol else 0.5 for d in (rate_a - rate_p).tolist()]


def towards_scales(readings: LegReadings, tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """s_k,m of the anterior and the posterior foot distance (4.4, after Eq. 13).

    The neighbour the leg approaches faster gets 1, the other 0 (it is moving away from it, or at
    least less towards it), so one distance always counts. An exact tie (leg 1 walking along x
    approaches legs 2 and 6 alike) and a leg that does not move split it 0.5 / 0.5."""
    cached = readings.cache.get('towards_scales')
    if cached is not None:
        return cached
    rate_a, rate_p = approach_rates(readings)
    s_a = np.array(_towards_anterior(rate_a, rate_p, tol))
    readings.cache['towards_scales'] = out = (s_a, 1.0 - s_a)
    return out


def _anterior_scale(r: LegReadings) -> np.ndarray:
    return towards_scales(r)[0]


def _posterior_scale(r: LegReadings) -> np.ndarray:
    return towards_scales(r)[1]


#: Neighbour foot distance limits (m). The minimum keeps feet (and the shins above them) apart;
#: the maximum is chosen so that the range's centre is the standing distance (0.239 m: six feet
#: 60 deg apart on a 0.239 m circle), where R is at its minimum like the joints at their centres.
FOOT_DISTANCE_MIN = 0.10


def standing_foot_distance(model: RobotModel = TIGERBUG) -> float:
    """Distance between neighbouring feet at the servo-centre standing pose (0.239 m)."""
    feet = foot_positions(STANDING_ANGLES, model)
    return float(np.linalg.norm(feet[1] - feet[0]))


def tigerbug_parameters(model: RobotModel = TIGERBUG,
                        distance_min: float = FOOT_DISTANCE_MIN,
                        distance_max: float | None = None) -> tuple[RestrictednessParameter, ...]:
    """The thesis' parameter table (4.4.2, 5.3.1): R(theta1), R(theta2), R(theta3), R(a), R(p)."""
    lo, hi = model.lower_limits, model.upper_limits
    if distance_max is None:
        distance_max = 2.0 * standing_foot_distance(model) - distance_min
    return (
        RestrictednessParameter('hip', float(lo[0]), float(hi[0]), _joint(0)),
        RestrictednessParameter('knee', float(lo[1]), float(hi[1]), _joint(1)),
        RestrictednessParameter('ankle', float(lo[2]), float(hi[2]), _joint(2)),
        RestrictednessParameter('anterior', distance_min, distance_max,
                                _neighbour_distance(0), _anterior_scale),
        RestrictednessParameter('posterior', distance_min, distance_max,
                                _neighbour_distance(1), _posterior_scale),
    )


def _lost_contact(r: LegReadings) -> np.ndarray:
    """s of R(contact): 1 for a stance foot whose ``sensors['contact']`` is False, else 0 (a
    swinging leg, a touching foot, or no sensor: blind)."""
    return _lost_contact_of(r.modes, r.sensors.get('contact'))


def _lost_contact_of(modes: np.ndarray | None, contact: np.ndarray | None) -> np.ndarray:
    """``_lost_contact`` of these modes and contacts."""
    if contact is None or modes is None:
        return _ZEROS
    return ((np.asarray(modes) == 0) & ~np.asarray(contact, dtype=bool)).astype(float)


_ZEROS = np.zeros(LEG_COUNT)
_ZEROS.flags.writeable = False
_THREE_ONES = [1.0] * (3 * LEG_COUNT)        # the joints' scales (s = 1), leg by leg
_ONE_ROW = _ONES.reshape(1, LEG_COUNT)          # R(contact)'s value row (1 each)


def contact_parameter() -> RestrictednessParameter:
    """R(contact), the sensor entry of 6.2.2 #3 (issue 12): a stance foot that lost its contact
    (``LegReadings.sensors['contact']``, False) is a slipping or unsupported leg, at its limit:
    R = 1 (Eq. 11 at the maximum) added to its total with s = 1; touching, swinging or blind, s = 0
    (the total is then the thesis' table's)."""
    return RestrictednessParameter('contact', 0.0, 1.0, _ones, _lost_contact)


class RestrictednessResult:
    """Equation 13's totals of the six legs, and per parameter its R (Eq. 11) and scales.

    ``total`` (6,) R_i; ``per_parameter`` (n, 6) R_ik (unscaled) and ``scales`` (n, 6) s_k,m, in
    the order of ``names``. These two may be given as ``detail_of``, a function returning both on
    first use (``Restrictedness.of_feet`` computes the totals alone; a gait cycle reads no more)."""
    __slots__ = ('total', 'names', 'ik', 'ik_feet', '_per_parameter', '_scales', '_detail_of')

    def __init__(self, total: np.ndarray, per_parameter: np.ndarray | None = None,
                 scales: np.ndarray | None = None, names: tuple[str, ...] = (),
                 ik: IKResult | None = None, ik_feet: np.ndarray | None = None, *,
                 detail_of: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None):
        if (per_parameter is None or scales is None) == (detail_of is None):
            raise ValueError('RestrictednessResult needs per_parameter and scales, or detail_of')
        self.total = total
        self.names = names
        #: ``Restrictedness.of_feet``: the closed-form IK whose angles the joint parameters read,
        #: and the feet (base_link, a copy) it was computed for; None from ``evaluate``
        self.ik = ik
        self.ik_feet = ik_feet
        self._per_parameter, self._scales, self._detail_of = per_parameter, scales, detail_of

    def _fill(self) -> None:
        if self._detail_of is not None:
            self._per_parameter, self._scales = self._detail_of()
            self._detail_of = None

    @property
    def per_parameter(self) -> np.ndarray:
        self._fill()
        assert self._per_parameter is not None
        return self._per_parameter

    @property
    def scales(self) -> np.ndarray:
        self._fill()
        assert self._scales is not None
        return self._scales

    def of(self, name: str) -> np.ndarray:
        return self.per_parameter[self.names.index(name)]

    def __repr__(self) -> str:
        return (f'RestrictednessResult(total={self.total!r}, per_parameter={self.per_parameter!r}, '
                f'scales={self.scales!r}, names={self.names!r})')


class Restrictedness:
    """Equation 13 over a parameter table. ``smoothing`` is Eq. 12's value (0.1 by default)."""

    def __init__(self, parameters: Sequence[RestrictednessParameter] | None = None,
                 smoothing: float = DEFAULT_SMOOTHING, model: RobotModel = TIGERBUG):
        self.model = model
        self.parameters = tuple(parameters) if parameters is not None else tigerbug_parameters(model)
        self._scales_cache: dict[tuple, np.ndarray] = {}    # _scales_array
        #: the thesis' table as built here: ``evaluate`` reads its five rows at once
        self._thesis_table = parameters is None
        #: ... with R(contact) after it (``with_parameter(contact_parameter())``, the free gait's)
        self._contact_row = False
        names = [p.name for p in self.parameters]
        if len(set(names)) != len(names):
            raise ValueError(f'duplicate restrictedness parameter names: {names}')
        self.names = tuple(names)
        self._mins = np.array([p.minimum for p in self.parameters])[:, None]
        self._maxs = np.array([p.maximum for p in self.parameters])[:, None]
        # (n, 6): one column per leg, the arrays Eq. 11 meets (no broadcasting per cycle)
        self._mid = np.repeat((self._mins + self._maxs) / 2.0, LEG_COUNT, axis=1)
        self._half = np.repeat((self._maxs - self._mins) / 2.0, LEG_COUNT, axis=1)
        self.smoothing = smoothing          # validated by the setter (sets eps)

    @property
    def smoothing(self) -> float:
        return self._smoothing

    @smoothing.setter
    def smoothing(self, value: float) -> None:
        if not (isinstance(value, (int, float)) and 0.0 < value < 1.0):
            raise ValueError(f'smoothing must be in (0, 1), got {value!r}')
        self._smoothing = float(value)
        self._eps = -math.log(self._smoothing) / self._half          # Eq. 12
        # each row's centre, half range and eps (the same for every leg), for ``thesis_totals``
        self._row_constants = list(zip(self._mid[:, 0].tolist(), self._half[:, 0].tolist(),
                                       self._eps[:, 0].tolist()))

    def with_parameter(self, parameter: RestrictednessParameter) -> 'Restrictedness':
        """A copy with one more table entry (e.g. a foot force sensor)."""
        out = Restrictedness(self.parameters + (parameter,), self._smoothing, self.model)
        if self._thesis_table and not self._contact_row and parameter.read is _ones \
                and parameter.scale is _lost_contact:           # R(contact): still read at once
            out._thesis_table = out._contact_row = True
        return out

    def minimum_total(self) -> float:
        """The least total R a leg can have: the smoothing times its scale factors summed, as they
        are standing still (for TigerBug 4 x 0.1 = 0.4, 5.3.1: three joints and one distance)."""
        feet = foot_positions(STANDING_ANGLES, self.model)
        readings = LegReadings(feet, np.zeros((LEG_COUNT, 3)))
        total = sum(float(np.max(p.scale(readings))) for p in self.parameters)
        return self._smoothing * total

    def evaluate(self, readings: LegReadings) -> RestrictednessResult:
        per, scales = self._detail(readings, self._eps)
        total = np.add.reduce(scales * per, axis=0)     # Eq. 13 (= np.sum, without its wrapper)
        return RestrictednessResult(total, per, scales, self.names)

    def _detail(self, readings: LegReadings, eps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """R_ik (Eq. 11 with Eq. 12's ``eps``) and the scales s_k,m of every entry, (n, 6) each."""
        motion = readings.motion
        if self._thesis_table and motion is not None:
            values, scales = self._thesis_rows(readings, motion)
        else:
            values, scales = self._rows([p.read(readings) for p in self.parameters]), \
                self._rows([p.scale(readings) for p in self.parameters])
        return self._eq11(values, eps), scales

    def _eq11(self, values: np.ndarray, eps: np.ndarray) -> np.ndarray:
        """R_ik of the table's entries (Eq. 11, with Eq. 12's ``eps``), (n, 6)."""
        return np.exp(eps * (np.abs(values - self._mid) - self._half))

    def thesis_totals(self, feet: np.ndarray, angles: np.ndarray, motion: np.ndarray,
                      modes: np.ndarray | None = None) -> list[float]:
        """Each leg's total R (Eq. 13), ``evaluate(LegReadings(feet, angles, motion)).total`` of the
        thesis' table (no R(contact)), leg by leg in plain floats: the same operations in the same
        order as ``evaluate`` (the same values to the bit), without some thirty numpy calls on 30
        numbers. Another table: ``evaluate``'s total."""
        totals = None
        if self._thesis_table and not self._contact_row:
            totals = self._plain_totals(feet.tolist(), angles.tolist(), motion.tolist(), None)
        if totals is None:
            return self.evaluate(LegReadings(feet, angles, motion, modes)).total.tolist()
        return totals

    def _plain_totals(self, f: list, q: list, m: list, lost: list[float] | None) -> list[float] | None:
        """The totals (Eq. 13) of the thesis' table, with R(contact) when ``lost`` (its scales)
        is given, from the feet, angles and motion as lists of rows: ``evaluate``'s operations in
        its order, leg by leg in plain floats. None where a value overflows (numpy's: inf)."""
        (mid1, half1, eps1), (mid2, half2, eps2), (mid3, half3, eps3), (mid_a, half_a, eps_a), \
            (mid_p, half_p, eps_p) = self._row_constants[:5]
        exp, sqrt = math.exp, math.sqrt
        anterior, posterior = f[1:] + f[:1], f[-1:] + f[:-1]         # leg k's k+1 and k-1 (ANTERIOR, POSTERIOR)
        totals = []
        try:
            for (x, y, z), (a0, a1, a2), (p0, p1, p2), (q1, q2, q3), (mx, my, _) in zip(f, anterior, posterior, q, m):
                ax, ay, az = a0 - x, a1 - y, a2 - z                       # _neighbour_vectors
                px, py, pz = p0 - x, p1 - y, p2 - z
                # _neighbour_distances: einsum sums x^2 and z^2 first (tested bit for bit)
                d_a = sqrt((ax * ax + az * az) + ay * ay)
                d_p = sqrt((px * px + pz * pz) + py * py)
                n_a, n_p = abs(complex(ax, ay)), abs(complex(px, py))      # = np.hypot (C hypot)
                rate_a = (mx * ax + my * ay) / (n_a if n_a > 1e-9 else 1e-9)   # _approach_rates
                rate_p = (mx * px + my * py) / (n_p if n_p > 1e-9 else 1e-9)
                d = rate_a - rate_p                                       # _towards_anterior
                s_a = 1.0 if d > 1e-12 else 0.0 if d < -1e-12 else 0.5
                # Eq. 11 of each parameter, Eq. 13 their sum with the scales (the joints' are 1)
                total = exp(eps1 * (abs(q1 - mid1) - half1)) + exp(eps2 * (abs(q2 - mid2) - half2))
                total = total + exp(eps3 * (abs(q3 - mid3) - half3))
                total = total + s_a * exp(eps_a * (abs(d_a - mid_a) - half_a))
                totals.append(total + (1.0 - s_a) * exp(eps_p * (abs(d_p - mid_p) - half_p)))
        except OverflowError:       # a distance or an R beyond the largest float
            return None
        if lost is not None and any(lost):
            # R(contact): its value is 1 (Eq. 11 at its maximum: exp(eps * 0)), its scale 0 or 1
            # (all 0: the totals as they are, t + 0.0 is t for every total >= 0 or NaN)
            totals = [t + s * 1.0 for t, s in zip(totals, lost)]
        return totals

    def _detail_of_rows(self, f: list, q: list, m: list, lost: list[float] | None,
                        eps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``_detail`` of the thesis' table (R(contact)'s scales ``lost``) from the rows
        ``_plain_totals`` read (the same numbers: the same values to the bit)."""
        motion = np.array(m)
        values, scales = self._thesis_rows(LegReadings(np.array(f), np.array(q), motion), motion, lost)
        return self._eq11(values, eps), scales

    def _thesis_rows(self, r: LegReadings, motion: np.ndarray,
                     lost: list[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The values and scales (5, 6) of the thesis' table (hip, knee, ankle, anterior,
        posterior), what its readers and scales give, in a handful of numpy calls; (6, 6) with
        R(contact) after it (its scales ``lost``, else read)."""
        vectors = r.feet.take(_NEIGHBOURS, axis=0) - r.feet             # _neighbour_vectors (take: = [])
        distances = np.sqrt(np.einsum('kij,kij->ki', vectors, vectors))  # _neighbour_distances
        rates = _approach_rates(motion, vectors)
        s_a = _towards_anterior(rates[0], rates[1], 1e-12)
        scales = _THREE_ONES + s_a + [1.0 - s for s in s_a]
        if self._contact_row:
            values = np.concatenate((np.asarray(r.angles, dtype=float).T, distances, _ONE_ROW))
            scales += _lost_contact(r).tolist() if lost is None else lost
        else:
            values = np.concatenate((np.asarray(r.angles, dtype=float).T, distances))
        return values, self._scales_array(scales)

    def _scales_array(self, scales: list[float]) -> np.ndarray:
        """(n, 6) of the scales leg by leg, row by row; a copy of the one made the last time these
        scales came (a few patterns of 0, 0.5 and 1 recur while walking)."""
        key = tuple(scales)
        cache = self._scales_cache
        known = cache.get(key)
        if known is None:
            if len(cache) >= 4096:
                cache.clear()
            known = cache[key] = np.array(scales).reshape(len(self.parameters), LEG_COUNT)
        return known.copy()

    def _rows(self, rows: list) -> np.ndarray:
        """(n, 6) from one row per parameter: six legs' values, or one value for all of them."""
        shape = (len(self.parameters), LEG_COUNT)
        try:
            out = np.array(rows, dtype=float)
        except ValueError:                  # rows of different shapes
            out = None
        if out is None or out.shape != shape:
            out = np.empty(shape)
            for i, row in enumerate(rows):
                out[i] = row
        return out

    def of_feet(self, feet: np.ndarray, motion: np.ndarray | Sequence[Sequence[float]] | None = None,
                modes: np.ndarray | None = None,
                sensors: Mapping[str, np.ndarray] | None = None,
                body_feet: np.ndarray | None = None) -> RestrictednessResult:
        """Restrictedness of foot positions: the joint angles come from the inverse kinematics,
        of ``body_feet`` (the same feet in base_link under a body posture) when given. The
        thesis' table (with R(contact) or not) and a motion: the totals leg by leg in plain floats
        (``_plain_totals``), R per parameter and the scales (``evaluate``'s) on first use. ``motion``
        (6, 3), or six rows (x, y, z) of floats (the free gait's, as it makes them: such a list is
        kept, not copied, for that later detail, so the caller must not change it afterwards)."""
        target = np.asarray(feet if body_feet is None else body_feet, dtype=float)
        ik = inverse_kinematics(target, self.model)
        ik_feet = target.copy()
        if self._thesis_table and motion is not None:
            f = ik_feet.tolist() if body_feet is None else np.asarray(feet, dtype=float).tolist()
            m = motion if isinstance(motion, list) else np.asarray(motion, dtype=float).tolist()
            q = ik.angles.tolist()
            lost = _lost_contact_of(modes, (sensors or {}).get('contact')).tolist() if self._contact_row else None
            totals = self._plain_totals(f, q, m, lost)
            if totals is not None:
                # the detail later from these rows (the caller may change its arrays) and eps as it
                # is now (the smoothing may change)
                result = RestrictednessResult(np.array(totals), names=self.names,
                                              detail_of=partial(self._detail_of_rows, f, q, m, lost, self._eps))
                result.ik, result.ik_feet = ik, ik_feet
                return result
        result = self.evaluate(LegReadings(feet, ik.angles, None if motion is None else np.asarray(motion, dtype=float),
                                           modes, dict(sensors or {})))
        result.ik, result.ik_feet = ik, ik_feet
        return result


def parameter_table(r: Restrictedness) -> list[tuple[str, float, float]]:
    """(name, minimum, maximum) of each entry, for reports."""
    return [(p.name, p.minimum, p.maximum) for p in r.parameters]


__all__ = ['ANTERIOR', 'POSTERIOR', 'DEFAULT_SMOOTHING', 'FOOT_DISTANCE_MIN', 'LegReadings',
           'Restrictedness', 'RestrictednessParameter', 'RestrictednessResult', 'approach_rates', 'contact_parameter',
           'parameter_restrictedness', 'parameter_table', 'standing_foot_distance',
           'tigerbug_parameters', 'towards_scales']
