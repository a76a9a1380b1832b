"""The restrictedness free gait (thesis 4.4.3, 4.5, 5.3.1): each leg decides from its own
restrictedness (``tigerbug.restrictedness``) when to swing; no pattern is programmed.

One ``FreeGait.step`` is one algorithm cycle:

1. Stance -> swing (4.4.3, 4.5.1, 4.5.4). The legs are checked in least-recently-used order: a
   FIFO of swing events, the leg that swung longest ago first; a leg that switches goes to the
   back. A stance leg switches when
     - both neighbours, anterior and posterior, are in stance -- against the modes as they are
       updated within the pass, so two neighbours never swing together (4.2.2, 4.4.3);
     - its restrictedness R is near the maximum: R >= max_restrictedness - ``near_band``;
     - it wants to: R is rising (4.5.1: R minus the previous cycle's R > 0; a leg that did not
       move keeps its last verdict) or it is blocked (over the maximum and not allowed to move:
       "it flags to be switched back into swing mode as soon as possible", 4.5.2);
     - no neighbour that also wants to swing, and could, is more restricted (4.4.3: a leg should
       not take the swing "when another leg may be in a more restricted configuration and has a
       stronger need"; ``yield_to_restricted``);
     - its opposite leg (k+3) has not just switched in this pass (``stagger``; a tie-break: without
       it a start that is symmetric under a half turn keeps that symmetry for ever and can lock
       into the pairs {1,4}, {2,5}, {3,6}, a pattern in which two legs wait blocked for a third of
       their cycle; the tripod never lifts opposite legs together, so it is not affected).
2. Stance motion (4.5.2). A stance leg moves with the ground only while R < max_restrictedness,
   or in its first stance cycle after landing (5.3.1: "allowed to be moved in the direction of the
   stance mode once"), or -- a generalisation of that exception so that a leg which landed deep in
   its restricted zone cannot freeze -- while its last move made R fall. Otherwise it is blocked.
   A restricted leg that one of these exceptions would carry out of its reach is blocked too.
   ``hold='leg'`` (default, the thesis): a blocked leg stays where it is in the body frame while
   the other stance legs carry the body on; on the robot its foot is dragged (``dragged``).
   ``hold='body'``: a blocked leg stops the body -- no stance foot moves that cycle, nothing is
   dragged, the body waits (it converges less reliably: the legs' phases only shift in swing).
   Either way the body does not move while two neighbours are in the air (only a starting state
   can be like that): their swings finish first, and no leg lifts next to a leg in the air.
3. Swing (4.5.3, Eq. 14). The foot lands ``swing_distance`` from where it lifted, along the
   direction the body walks at that foot (re-aimed every cycle, so a change of direction needs no
   reset; the landing point stays within ``reach`` of the leg's home and, under a body posture
   (``posture``), within what the leg can reach under it). Its height is Eq. 14,
   foot_height * sin(omega * s) with omega = pi / swing_distance, s the swing's progress; s grows
   each cycle by the stance feet's travel of the cycle (the same differential motion, so a swing
   takes as long as a stance stroke of the same length and the duty factor tends to 1/2), bounded
   to swings of ``min_swing_cycles`` .. ``max_swing_cycles`` cycles (so a leg still lands when the
   body stops). The swing ends when the foot is back on the ground (s = swing_distance).

Rules beyond the thesis are switches of ``FreeRules`` (``GaitParams.free_rules``, or ``rules=``
for one gait): ``near_band``, ``priority`` (lru | fixed | adaptive), ``yield_to_restricted``,
``stagger``, ``move_while_relieved`` (keep moving while R falls), ``landing_clamp`` (the landing
point within ``reach``), ``wait_unsupported`` (the body waits while two neighbours are in the
air), ``follow_landing`` (a leg also lifts the cycle after a neighbour landed: each leg in
anti-phase with its neighbours, which is the tripod) and ``start_in_step`` (below);
``FreeRules.thesis()`` turns them all to the thesis' literal reading (tigerbug.gait.free_rules).

Start in step (``start_in_step``). From standing every foot is at home, the middle of its stroke,
and the restrictedness rules alone need tens of cycles to bring the legs into the tripod's phase
(Table 4). With the rule, a walk from standing begins as a tripod that is already in step: a
swing not yet begun (its foot on the ground) is set down; the legs in the air, if they span both
tripods, land first (nothing lifts meanwhile, and the body waits while neighbours are in the
air); then one tripod -- the one the start's swings belong to, else the more restricted --
takes a half step (half swing_distance, half as high, at the same pace: from mid-stroke to the
front of its stroke) while the legs of it already in the air finish theirs, and the other tripod
lifts, for a whole swing, the cycle after it has landed. From then on the other rules decide
(with ``follow_landing`` the tripod goes on in step). It never lifts a leg next to one in the
air.

With foot contact (a ``Footing`` with ``contact``, from the gait controller's `foot_contacts` or
``run_walk(contacts=True)``; issue 12, docs/free_gait.md): a swing's first try lands half a swing
ahead of home (the stance strokes stay centred while legs wait for contact); it ends where its foot touches in
the descending half (an obstacle), or searches down to ``search_depth`` below the ground at its
nominal end; a hole is retried nearer home ``foothold_retries`` times, then the step is given up
(the leg held up, never put in stance without ground); a stance foot that lost contact gets
R(contact) (``tigerbug.restrictedness.contact_parameter``, 6.2.2 #3); a leg lifts only if the
other stance feet that touch hold the body (4.2.2). Blind (no contact): none of it, the thesis'.
Every leg lifts only once its neighbours' touchdown is complete (``Footing.may_lift``). Late
contacts (``Footing.lag``: of the command that many cycles before the last, matched by stamp) are
judged against the legs as they were commanded then: a contact measured before a swing's
descending half is no touchdown, a swing lands at the height it touched at, a descending foot goes
no more than ``contact_overshoot`` below where a contact last saw it free, and a leg that landed
on a contact counts as down until a contact of its stance arrives.

Omnidirectional: the stance motion is the ``BodyStep`` (x, y, yaw and any mix), restrictedness
sees joint angles and foot distances whatever the direction, and the swing aims along each foot's
own direction of travel. Convergence (5.4.1): a ``ConvergenceDetector`` watches the modes;
``pattern_name`` and ``converged_cycle`` report what it recognised.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Iterable, Sequence

import numpy as np

from ..convergence import TRIPOD_GROUPS, ConvergenceDetector
from ..kinematics import inverse_kinematics, unclamped
from ..model import LEG_COUNT, TIGERBUG, RobotModel
from ..restrictedness import Restrictedness, contact_parameter
from ..support import points_margin
from ..workspace import home_feet
from .base import (STANCE, SWING, BodyStep, Footing, GaitBase, GaitOutput, GaitParams, LegsState, leg_state,
                   lift_allowed)
from .free_rules import FreeRules
from .swing import swing_omega

HOLDS = ('leg', 'body')
DEFAULT_NEAR_BAND = FreeRules().near_band   # "near the maximum" (4.4.3): within this much R below it
DEFAULT_REACH = 0.055           # m: a landing point stays this close to home (INTERFACE: +-58 mm)
_TINY = 1e-12
_YIELD_TOL = 1e-9
_NAN6 = np.full(LEG_COUNT, np.nan)
_ALL_LEGS = np.ones(LEG_COUNT, dtype=bool)
_ALL_LEGS.flags.writeable = False
_NO_LEGS = np.zeros(LEG_COUNT, dtype=bool)
_NO_LEGS.flags.writeable = False
_STILL = (0.0, 0.0, 0.0)           # the motion of a foot that stays where it is
_LANDING_BISECTIONS = 6         # a landing pulled back into reach: to 1/64 of its offset from home
_NEVER = 2 ** 62                # ``FreeState.armed`` of a leg whose contact is no touchdown yet
_HEIGHTS = 32                   # cycles of the feet's z kept (``FreeState.heights``)


@dataclass
class FreeState(LegsState):
    """The free gait's state between cycles (``feet``, ``modes``, ``body_moved``, ``walking`` of
    ``LegsState``): copied, advanced, then committed."""
    progress: np.ndarray        # (6,) fraction of the swing covered, 0..1
    share: np.ndarray           # (6,) each foot's speed over the fastest foot's (arcs: inner < 1)
    lift: np.ndarray            # (6, 3) where each swing began
    lift_unknown: np.ndarray    # (6,) bool: a swing taken over, its lift point not yet placed
    direction: np.ndarray       # (6, 3) unit direction of travel of each foot in swing
    r: np.ndarray               # (6,) total restrictedness of the current feet (Eq. 13)
    # (the legs' flags as tuples of six bools: a cycle reads and makes them leg by leg)
    rising: tuple[bool, ...]        # 4.5.1 verdict
    falling: tuple[bool, ...]       # the last stance move lowered R
    just_landed: tuple[bool, ...]   # first stance cycle after a swing
    blocked: tuple[bool, ...]       # stance leg not allowed to move (4.5.2)
    lru: tuple[int, ...]        # legs, least recently swung first (4.5.4)
    dragged: np.ndarray         # (6,) stance feet left behind while the body moved
    result: object              # RestrictednessResult of ``feet``
    # ``start_in_step``: 0 standing (a walk not begun), 1 the front tripod completes its half
    # swing, 2 the rear tripod lifts, 3 begun (the rules alone decide)
    start_stage: int = 0
    start_front: int = 0        # index into TRIPOD_GROUPS of the front tripod
    span: np.ndarray = field(default_factory=lambda: np.ones(LEG_COUNT))  # (6,) swing length / swing_distance
    # With foot contact (Footing.contact): a swing at its nominal end without ground searches down
    searching: np.ndarray = field(default_factory=lambda: np.zeros(LEG_COUNT, dtype=bool))
    tries: np.ndarray = field(default_factory=lambda: np.zeros(LEG_COUNT, dtype=int))  # holes met this step
    gave_up: np.ndarray = field(default_factory=lambda: np.zeros(LEG_COUNT, dtype=bool))  # no foothold: in the air
    waited: np.ndarray = field(default_factory=lambda: np.zeros(LEG_COUNT, dtype=int))  # cycles at the nominal end
    held: np.ndarray = field(default_factory=lambda: np.zeros(LEG_COUNT, dtype=int))  # cycles held up, given up
    # Late contacts (``Footing.lag``): a reading of ``lag`` cycles before the last is judged against
    # the legs as they were commanded then. ``count``: the cycles advanced (this state's feet are
    # those commanded in cycle ``count``); ``armed``: the cycle from which a contact is this swing's
    # touchdown (its descending half, searching or held up; ``_NEVER``: not yet); ``landed``: the
    # cycle it landed on a contact (-1: not); ``heights``: the feet's z of the last ``_HEIGHTS``
    # cycles, the newest last (``armed`` and ``heights`` are kept only while the gait has contact)
    count: int = 0
    armed: tuple[int, ...] = (0,) * LEG_COUNT
    landed: tuple[int, ...] = (-1,) * LEG_COUNT     # the cycle each leg landed on a contact (-1: not)
    heights: tuple[tuple[float, ...], ...] = ()

    def copy(self) -> FreeState:
        """``LegsState.copy`` (the arrays copied, the rest shared) without ``dataclasses.replace``
        and its __init__."""
        new = object.__new__(type(self))
        new.__dict__.update({k: v.copy() if isinstance(v, np.ndarray) else v for k, v in self.__dict__.items()})
        return new

    def for_cycle(self) -> FreeState:
        """The state a cycle advances (``FreeGait._advance``): a copy of the arrays the cycle
        changes in place (``_CHANGED_IN_PLACE``); the others it replaces whole, so they are shared."""
        new = object.__new__(type(self))
        d = new.__dict__
        d.update(self.__dict__)
        for k in _CHANGED_IN_PLACE:
            d[k] = d[k].copy()
        return new


#: The ``FreeState`` arrays a cycle changes in place (the others it replaces, or copies where it
#: changes them: a switch, a landing, ``_lift``, ``_touchdown``; see ``_with``).
_CHANGED_IN_PLACE = ('modes',)


def _with(values: np.ndarray, legs, value) -> np.ndarray:
    """A copy of ``values`` with ``value`` at ``legs`` (a state's array that may be shared with the
    state the cycle started from is never changed in place)."""
    out = values.copy()
    out[legs] = value
    return out


def _armed(s: FreeState) -> tuple[int, ...]:
    """``s.armed``; where it was not kept (blind before): the legs' as they are, armed now."""
    if s.armed:
        return s.armed
    return tuple(s.count if m == SWING and (pr >= 0.5 or se or g) else _NEVER for m, pr, se, g in
                 zip(s.modes.tolist(), s.progress.tolist(), s.searching.tolist(), s.gave_up.tolist()))


def _seen_heights(s: FreeState, lag: int) -> tuple[float, ...]:
    """The feet's z as commanded ``lag`` cycles before ``s`` (the oldest kept, or where they are
    if none are kept)."""
    h = s.heights
    if not h:
        return tuple(s.feet[:, 2].tolist())
    return h[-1 - lag] if lag < len(h) else h[0]


def _hypot(x: float, y: float) -> float:
    """``np.hypot(x, y)`` of two floats: both are the C library's hypot (complex's abs calls it
    for finite parts), without numpy's conversions of lists of six; where the result overflows
    abs raises and np.hypot gives inf, so that case goes to numpy."""
    try:
        return abs(complex(x, y))
    except OverflowError:
        return float(np.hypot(x, y))


def _same(a: float, b: float) -> bool:
    """``a`` and ``b`` are the same float to the bit (a zero's sign too; NaN never is)."""
    return a == b and (a != 0.0 or math.copysign(1.0, a) == math.copysign(1.0, b))


def _sines(phase: list[float]) -> list[float]:
    """``np.sin(phase).tolist()`` of a list of floats, leg by leg: numpy's float64 sine is the C
    library's here (tested bit for bit, ``test_math_sin_is_np_sin_bit_for_bit``); where math.sin
    raises (an infinite phase; numpy gives NaN) the list goes to numpy."""
    try:
        return [math.sin(x) for x in phase]
    except ValueError:
        return np.sin(phase).tolist()


def _some(mask: np.ndarray) -> bool:
    """``mask.any()`` of a bool array, without the method's Python wrapper."""
    return bool(np.count_nonzero(mask))


class FreeGait(GaitBase[FreeState]):
    """The restrictedness free gait. Built from the current ``feet`` and ``modes`` of whatever ran
    before (no reset of the legs): a leg in the air continues its swing from its height."""

    name = 'free'
    reports_restrictedness = True

    def __init__(self, feet: np.ndarray, modes: Sequence[int], params: GaitParams | None = None,
                 model: RobotModel = TIGERBUG, *, ground_z: float | None = None,
                 restrictedness: Restrictedness | None = None, hold: str = 'leg',
                 rules: FreeRules | str | None = None,
                 reach: float = DEFAULT_REACH, swing_progress: Iterable[float] | None = None,
                 lru_order: Iterable[int] | None = None, convergence_repeats: int = 4):
        feet, modes = leg_state(feet, modes)
        if hold not in HOLDS:
            raise ValueError(f'hold must be one of {HOLDS}, got {hold!r}')
        if not (math.isfinite(reach) and reach >= 0.0):
            raise ValueError(f'reach must be finite and >= 0, got {reach!r}')
        if isinstance(rules, str):
            rules = FreeRules.preset(rules)
        if rules is not None and not isinstance(rules, FreeRules):
            raise ValueError(f'rules must be FreeRules, a preset name or None, got {rules!r}')
        #: Rules fixed for this gait (None: ``params.free_rules``, which may change per cycle).
        self.rules_override = rules
        self.params = params if params is not None else GaitParams()   # before GaitBase: used below
        self.model = model
        # the thesis' table (4.4.2) and R(contact) (6.2.2 #3: 0 while blind or touching)
        self.restrictedness = restrictedness or Restrictedness(
            smoothing=self.params.smoothing, model=model).with_parameter(contact_parameter())
        self.hold = hold
        self.reach = float(reach)
        stance = modes == STANCE
        if ground_z is None:
            ground_z = float(np.median(feet[stance, 2])) if np.any(stance) else \
                float(home_feet(model)[0, 2])
        super().__init__(self.params, ground_z)
        self.home = home_feet(model, self.ground_z)
        self._home_rows = self.home.tolist()            # (``_landing``'s, leg by leg)
        feet[stance, 2] = self.ground_z                 # stance feet are on the ground
        if swing_progress is not None:
            progress = np.clip(np.array(list(swing_progress), dtype=float).reshape(LEG_COUNT), 0.0, 1.0)
        else:
            progress = self._progress_from_height(feet[:, 2] - self.ground_z)
        progress[stance] = 0.0
        order = tuple(lru_order) if lru_order is not None else tuple(range(LEG_COUNT))
        if sorted(order) != list(range(LEG_COUNT)):
            raise ValueError('lru_order must be a permutation of 0..5')
        lift = feet.copy()
        lift[:, 2] = self.ground_z
        direction = np.tile([1.0, 0.0, 0.0], (LEG_COUNT, 1))     # until the first command
        result = self.restrictedness.of_feet(feet, None, modes)
        none = (False,) * LEG_COUNT
        self._s = FreeState(feet, modes, BodyStep(), False, progress, np.ones(LEG_COUNT), lift,
                            ~stance, direction, result.total.copy(), none, none, none, none, order,
                            np.zeros(LEG_COUNT, dtype=bool), result)
        self._s.armed = tuple(0 if m == SWING and pr >= 0.5 else _NEVER
                              for m, pr in zip(modes.tolist(), progress.tolist()))
        self._s.heights = (tuple(feet[:, 2].tolist()),)
        self.detector = ConvergenceDetector(repeats=convergence_repeats)

    @property
    def rules(self) -> FreeRules:
        """The rules in force (``FreeRules``): the override, else ``params.free_rules``."""
        if self.rules_override is not None:
            return self.rules_override
        return getattr(self.params, 'free_rules', None) or FreeRules()

    # ---- the Gait protocol (feet, modes, body_moved, walking: GaitBase) and more ----

    @property
    def restrictedness_values(self) -> np.ndarray:
        """Each leg's total R (Eq. 13) at its current foot position."""
        return self._s.r.copy()

    @property
    def result(self):
        """The current ``RestrictednessResult`` (R per parameter, scales)."""
        return self._s.result

    @property
    def lru(self) -> list[int]:
        """Legs (0-based) in the order they are checked, least recently swung first."""
        return list(self._s.lru)

    @property
    def blocked(self) -> np.ndarray:
        """Stance legs over the maximum that may not move (4.5.2), as of the last cycle."""
        return np.array(self._s.blocked)

    @property
    def swing_progress(self) -> np.ndarray:
        """Fraction of its swing each leg has covered (0 in stance)."""
        return self._s.progress.copy()

    @property
    def lift_points(self) -> np.ndarray:
        """Where each leg's current (or last) swing began, neutral body frame."""
        return self._s.lift.copy()

    @property
    def dragged(self) -> np.ndarray:
        """Stance legs held in place last cycle while the body moved (their feet slid)."""
        return self._s.dragged.copy()

    @property
    def pattern(self):
        """The recognised ``tigerbug.convergence.Pattern`` or None."""
        return self.detector.pattern

    @property
    def pattern_name(self) -> str:
        return self.detector.name if self.walking else ''

    @property
    def converged_cycle(self) -> int:
        """Cycle at which the current pattern was recognised (its 4th repetition), 0 if none."""
        p = self.detector.pattern
        return int(p.detected_at) if p is not None else 0

    def set_params(self, params: GaitParams) -> None:
        """New parameters from the next cycle on (a swing keeps its fraction of progress)."""
        self.params = params
        self.restrictedness.smoothing = params.smoothing

    def max_travel_per_cycle(self) -> float:
        """Largest foot travel per cycle the swing keeps up with (a swing of min_swing_cycles)."""
        return self.params.swing_distance / max(self.params.min_swing_cycles, 1.0)

    def _output(self, s: FreeState) -> GaitOutput:
        return GaitOutput(s.feet.copy(), s.modes.copy(), s.r.copy(), _NAN6.copy())

    # ---- one algorithm cycle ----
    # step(body_step, commanded): GaitBase. ``commanded`` (optional): the step asked for before
    # the controller scaled it down to keep the feet in reach -- the swings keep its pace and
    # direction.
    def _committed(self, s: FreeState) -> None:
        if not s.walking and not (s.modes == SWING).any():
            self.detector.reset()           # standing: a walk that starts again starts afresh
        self.detector.update(s.modes)

    def _advance(self, s0: FreeState, body_step: BodyStep, commanded: BodyStep | None = None,
                 posture=None, footing: Footing | None = None) -> FreeState:
        """The state after one cycle from ``s0`` under body ``posture`` (pure). The feet's
        geometry goes leg by leg in plain floats (a handful of numbers, where numpy's per-call
        cost would dominate; +, -, *, / and comparisons give the same values; hypot and sin the C
        library's, as numpy's)."""
        p = self.params
        rules = self.rules
        if not isinstance(body_step, BodyStep) or not body_step.is_finite():
            body_step = BodyStep()
        pace = commanded if isinstance(commanded, BodyStep) and commanded.is_finite() else body_step
        s = s0.for_cycle()
        s.walking = not body_step.is_zero()
        feet, modes = s.feet, s.modes
        old_r = s.r

        # The ground under each foot this cycle; the opposite of its motion is where swings aim.
        rows = feet.tolist()
        ground = body_step.ground_motion_rows(rows)
        delta = [(g[0] - f[0], g[1] - f[1], 0.0) for g, f in zip(ground, rows)]
        aim = delta if pace is body_step else \
            [(g[0] - f[0], g[1] - f[1], 0.0) for g, f in zip(pace.ground_motion_rows(rows), rows)]
        speed = [_hypot(a[0], a[1]) for a in aim]
        fastest_foot = max(speed)
        if fastest_foot > _TINY:                    # some foot moves: its direction of travel
            direction = s.direction.tolist()
            turned = False
            for row, a, v in zip(direction, aim, speed):
                if v > _TINY:
                    ux, uy = -a[0] / v, -a[1] / v
                    if not (_same(ux, row[0]) and _same(uy, row[1])):
                        row[0], row[1] = ux, uy
                        turned = True
            if turned:                              # (else the arrays stay: the same numbers)
                s.direction = np.array(direction)
            share = [v / fastest_foot for v in speed]   # (>= +0.0 or NaN: list equality is exact)
            if share != s.share.tolist():
                s.share = np.array(share)
        # Foot contact (issue 12): ``touching`` are the feet that carry (a stance foot whose
        # touchdown is not complete yet counts as touching: it has had no chance to report).
        sensed = footing is not None and not footing.blind
        if sensed and footing is not None and footing.lag:
            footing = self._landed_down(s, footing)
        may_lift = lift_allowed(footing)         # the lift rule (Footing, issue 18)
        touching = footing.touching() if footing is not None and sensed else _ALL_LEGS
        starting = rules.start_in_step and self._start_in_step(s, old_r, may_lift)
        if _some(s.lift_unknown):           # a swing taken over began ``progress`` behind the foot
            k = s.lift_unknown
            back = s.progress[k] * p.swing_distance * s.share[k] * s.span[k]
            s.lift = _with(s.lift, (k, slice(0, 2)), feet[k, :2] - s.direction[k, :2] * back[:, None])
            s.lift_unknown = k & ~(np.array(speed) > _TINY)

        # 1. stance -> swing, in the order of ``rules.priority`` (4.4.3, 4.5.1, 4.5.4, 6.3.4).
        # The legs' flags leg by leg, as lists of bools.
        air = [m != STANCE for m in modes.tolist()]
        rr = old_r.tolist()
        rising, falling, just_landed = list(s.rising), list(s.falling), list(s.just_landed)
        near = p.max_restrictedness - rules.near_band
        want = [False] * LEG_COUNT
        if not starting:
            want = [not a and r >= near and (up or b) for a, r, up, b in zip(air, rr, rising, s.blocked)]
            if rules.follow_landing:
                # a leg lifts as its neighbours come down: one of them has just landed, it has not
                floor = rules.follow_floor
                want = [w or (not air[k] and (just_landed[(k + 1) % LEG_COUNT] or just_landed[k - 1])
                              and not just_landed[k] and rr[k] >= floor) for k, w in enumerate(want)]
        # a leg lifts only while its neighbours' touchdown is complete
        want = [w and m for w, m in zip(want, may_lift.tolist())]
        if any(want):
            switched = []
            for k in self._check_order(s, rr, rules.priority):
                a, q = (k + 1) % LEG_COUNT, k - 1          # anterior, posterior (0-based)
                if not want[k] or air[a] or air[q]:
                    continue
                if rules.yield_to_restricted and any(
                        want[j] and not air[j] and rr[j] > rr[k] + _YIELD_TOL
                        and not air[(j + 1) % LEG_COUNT] and not air[j - 1]
                        for j in (a, q % LEG_COUNT)):
                    continue        # 4.4.3: a more restricted neighbour needs the swing more
                if rules.stagger and (k + 3) % LEG_COUNT in switched:
                    continue
                if sensed and not self._stable_without(feet, air, touching, k, posture):
                    continue        # the feet that touch would not hold the body without it
                air[k] = True
                switched.append(k)
            if switched:
                modes[switched] = SWING
                s.progress = _with(s.progress, switched, 0.0)
                s.lift = _with(s.lift, switched, feet[switched])        # z: where the foot stood
                s.lift_unknown = _with(s.lift_unknown, switched, False)
                s.lru = tuple(k for k in s.lru if k not in switched) + tuple(switched)
                for k in switched:              # (s.rising, .falling, .just_landed: from these below)
                    rising[k] = falling[k] = just_landed[k] = False

        # 2. stance motion (4.5.2).
        stance = [not a for a in air]
        limit = p.max_restrictedness
        relieved = falling if rules.move_while_relieved else [False] * LEG_COUNT
        may_move = [st and (r < limit or j or f) for st, r, j, f in zip(stance, rr, just_landed, relieved)]
        blocked = [st and not m for st, m in zip(stance, may_move)]
        unsafe = rules.wait_unsupported and any(air[k] and air[(k + 1) % LEG_COUNT] for k in range(LEG_COUNT))
        if unsafe or (self.hold == 'body' and any(blocked)):
            move = [False] * LEG_COUNT
        else:
            move = stance if self.hold == 'body' else may_move
        # A restricted leg moved by an exception (just landed, relieved) is never carried out of
        # its reach: it is blocked instead (with hold='body' the body waits).
        excepted = [m and r >= limit for m, r in zip(move, rr)]
        legs = [k for k in range(LEG_COUNT) if excepted[k]]
        # (no posture and no clamp in their closed-form IK: each is reachable, no IK of the stance)
        if legs and (posture is not None or not unclamped(ground, legs, self.model)):
            moved_feet = np.array(ground)
            reach = inverse_kinematics(moved_feet if posture is None else posture.feet_in_body(moved_feet),
                                       self.model).reachable.tolist()
            out_of_reach = [e and not ok for e, ok in zip(excepted, reach)]
            if any(out_of_reach):
                blocked = [b or o for b, o in zip(blocked, out_of_reach)]
                if self.hold == 'body':
                    move = [False] * LEG_COUNT
                else:
                    move = [m and not b for m, b in zip(move, blocked)]
        new = [g if m else f for g, f, m in zip(ground, rows, move)]
        motion = [d if m else _STILL for d, m in zip(delta, move)]

        # 3. swing (4.5.3, Eq. 14).
        swing_legs = [k for k in range(LEG_COUNT) if air[k]]
        landed = [False] * LEG_COUNT
        if swing_legs:
            landed = self._swing(s, swing_legs, rows, new, motion, fastest_foot, rules, posture, sensed,
                                 footing)
        new_feet = np.array(new)

        # Restrictedness of the new pose (Eq. 13) and its trend (4.5.1).
        body_feet = None if posture is None else posture.feet_in_body(new_feet)
        # R(contact): a stance foot that lost its contact (its touchdown was complete) is restricted
        sensors = {'contact': touching} if sensed else None
        result = self.restrictedness.of_feet(new_feet, motion, modes, sensors=sensors,
                                             body_feet=body_feet)
        r = result.total
        for k, (m, now, was) in enumerate(zip(move, r.tolist(), rr)):
            if m:
                down = now - was < -_TINY
                rising[k] = (rising[k] and not down) or now - was > _TINY
                falling[k] = down
            if landed[k]:
                rising[k] = falling[k] = False
            just_landed[k] = (just_landed[k] and not m) or landed[k]
        s.rising, s.falling, s.just_landed = tuple(rising), tuple(falling), tuple(just_landed)
        s.blocked = tuple([b and not a for b, a in zip(blocked, air)])
        if unsafe or not any(move):
            s.body_moved = BodyStep()
            s.dragged = _NO_LEGS
        else:
            s.body_moved = body_step
            dragged = [st and not m for st, m in zip(stance, move)]
            s.dragged = np.array(dragged) if any(dragged) and not body_step.is_zero() else _NO_LEGS
        s.feet = new_feet
        s.r = r.copy()
        s.result = result
        self._count(s, s0, sensed)
        return s

    def _unseen_descent(self, s: FreeState, legs: list, rows: list, new: list, lag: int) -> list[int]:
        """Late contacts (of ``lag`` cycles before the last): the ``legs`` in the descending half
        of their swing, already below the height the newest contact saw them free at (``rows``:
        where they are), whose move to ``new`` would take them more than ``contact_overshoot``
        below it. Each waits where it is until a contact has seen more. A foot seen where it is
        always takes its next step, as with contacts on time; so a foot that touched is pushed on
        into the ground no further than one step or ``contact_overshoot`` (blind for ``lag``
        cycles the arc would push it up to ``lag`` steps deeper: at 20 Hz a step near its end
        is a third of ``foot_height``)."""
        seen = _seen_heights(s, lag)
        armed = _armed(s)
        bound = self.params.contact_overshoot + 1e-12
        return [k for k in legs if armed[k] <= s.count and seen[k] - rows[k][2] > 1e-12
                and seen[k] - new[k][2] > bound]

    @staticmethod
    def _landed_down(s: FreeState, footing: Footing) -> Footing:
        """Late contacts (``footing.lag`` > 0): a stance leg that landed on a contact has its
        touchdown complete until a contact of its stance arrives (the one it landed on was measured
        where it stands: the controller, which counts only contacts of a leg's stance, sees none
        yet)."""
        of = s.count - footing.lag
        stance = (s.modes == STANCE).tolist()
        down = footing.down.tolist()
        extra = [st and not d and at > of for st, d, at in zip(stance, down, s.landed)]
        if not any(extra):
            return footing
        return replace(footing, down=np.array([d or e for d, e in zip(down, extra)]))

    @staticmethod
    def _count(s: FreeState, s0: FreeState, sensed: bool) -> None:
        """The bookkeeping of late contacts (in place): ``count``, and with contact ``armed`` and
        ``heights`` (blind, not kept: () -- a blind gait pays nothing for them; the first cycles
        with contact then judge from the legs as they are)."""
        s.count = n = s0.count + 1
        if not sensed:
            s.armed = s.heights = ()
            return
        z = s.feet[:, 2].tolist()
        swing = [m == SWING for m in s.modes.tolist()]
        armed = [(a if a < n else n) if sw and (pr >= 0.5 or se or g) else _NEVER for a, sw, pr, se, g in
                 zip(s0.armed or (n,) * LEG_COUNT, swing, s.progress.tolist(), s.searching.tolist(),
                     s.gave_up.tolist())]
        s.armed = tuple(armed)
        s.heights = s0.heights[-(_HEIGHTS - 1):] + (tuple(z),)

    def _swing(self, s: FreeState, legs: list, rows: list, new: list, motion: list, fastest_foot: float,
               rules: FreeRules, posture, sensed: bool, footing: Footing | None) -> list[bool]:
        """Step 3 of the cycle (4.5.3, Eq. 14), in place on ``s``, ``new`` and ``motion`` (rows
        of the feet, lists): the swings of ``legs`` advance from ``rows``, the feet at the
        cycle's start. Returns the legs that land."""
        p = self.params
        d = p.swing_distance
        # The fastest foot's swing covers d at the stance feet's pace, within the swing-time
        # bounds; every swing advances by the same fraction (a slower foot, on the inside of
        # an arc, swings proportionally less far: all stance strokes then take equally long).
        fastest = d / max(p.min_swing_cycles, 1.0)
        slowest = d / max(p.max_swing_cycles, 1.0)
        du = min(max(rules.swing_pace * fastest_foot, slowest), fastest) / d
        target = self._landing(s, posture, rules.landing_clamp, centred=sensed)
        prog, span = s.progress.tolist(), s.span.tolist()
        advance, step_x, step_y = [], [], []
        for k in legs:
            left = 1.0 - prog[k]
            a = min(du / span[k], left)             # a shorter swing (span < 1) at the same pace
            frac = a / max(left, _TINY)
            frac = 0.0 if 0.0 > frac else 1.0 if 1.0 < frac else frac
            advance.append(a)
            step_x.append((target[k][0] - rows[k][0]) * frac)
            step_y.append((target[k][1] - rows[k][1]) * frac)
        # a re-aimed swing (the command turned) speeds up at most to twice its pace: if its new
        # landing point is further, the foot lands short of it
        cap = 2.0 * du * d
        length = [_hypot(x, y) for x, y in zip(step_x, step_y)]
        # Eq. 14 over the swing's own length (a shorter swing lifts proportionally less high)
        omega = swing_omega(d)
        prog_new = list(prog)
        phase = [0.0] * LEG_COUNT
        for i, k in enumerate(legs):
            pn = prog_new[k] = prog[k] + advance[i]
            phase[k] = omega * (0.0 if 0.0 > pn * d else d if d < pn * d else pn * d)
        sine = _sines(phase)
        gz = self.ground_z
        lift = s.lift.tolist()
        for i, k in enumerate(legs):
            sx, sy = step_x[i], step_y[i]
            if length[i] > cap:
                c = cap / length[i]
                sx, sy = sx * c, sy * c
            fx, fy, _ = rows[k]
            x, y = fx + sx, fy + sy
            pn = prog_new[k]
            height = p.foot_height * span[k] * sine[k]
            # from the lift point's height (on an obstacle: above the ground) down to the ground
            lz = lift[k][2]
            new[k] = (x, y, lz + (gz - lz) * (0.0 if 0.0 > pn else 1.0 if 1.0 < pn else pn) + height)
            motion[k] = (x - fx, y - fy, 0.0)
        lag = footing.lag if sensed and footing is not None else 0
        if lag:     # late contacts: a descending foot goes no deeper than a contact has seen it free
            for k in self._unseen_descent(s, legs, rows, new, lag):
                new[k], motion[k], prog_new[k] = rows[k], _STILL, prog[k]
        if sensed:
            assert footing is not None and footing.contact is not None
            swinging = np.zeros(LEG_COUNT, dtype=bool)
            swinging[legs] = True
            feet_new = np.array(new)
            progress = np.array(prog_new)
            touched = self._touchdown(s, s.feet, feet_new, progress, swinging, footing.contact, footing.lag)
            new[:] = feet_new.tolist()
            s.progress = np.where(swinging & ~touched, np.minimum(progress, 1.0), 0.0)
            landed = touched.tolist()
            landing = [k for k in range(LEG_COUNT) if landed[k]]
        else:
            landing = [k for k in legs if prog_new[k] >= 1.0 - 1e-12]
            landed = [False] * LEG_COUNT
            progress = [0.0] * LEG_COUNT
            for k in landing:
                landed[k] = True
            for k in legs:
                if not landed[k]:
                    progress[k] = min(prog_new[k], 1.0)
            s.progress = np.array(progress)
            for k in landing:                       # back on the ground
                new[k] = (new[k][0], new[k][1], gz)
        if landing:                                 # stance (4.4.3)
            if sensed:
                n = s.count + 1
                s.landed = tuple(n if k in landing else v for k, v in enumerate(s.landed))
            s.span = _with(s.span, landing, 1.0)
            s.modes[landing] = STANCE
            s.tries = s.tries.copy()                # (not copied for the cycle: where it changes)
            s.tries[landing] = 0
        return landed

    def _start_in_step(self, s: FreeState, r: np.ndarray, may_lift: np.ndarray) -> bool:
        """``start_in_step`` (in place): a walk from standing begins in the tripod's phase. Returns
        whether the start still decides the lifts (the other lift rules wait). A tripod lifts only
        once the lift rule lets all its legs (``may_lift``: the neighbours' touchdown complete)."""
        if s.walking and s.start_stage == 3:   # begun: the rules alone decide
            return False
        modes = s.modes
        air = modes == SWING
        if not s.walking:
            if not air.any():
                s.start_stage = 0
            return False
        if s.start_stage == 0:
            # a swing not begun (its foot still on the ground) is set down: the leg is in stance
            unbegun = air & (s.progress <= 0.0) & (s.feet[:, 2] <= self.ground_z + _TINY)
            if unbegun.any():
                modes[unbegun] = STANCE
                air = modes == SWING
            inside = [t for t in TRIPOD_GROUPS if all(k in t for k in np.flatnonzero(air))]
            if not air.any():
                front = int(np.argmax([sum(r[k] for k in t) for t in TRIPOD_GROUPS]))
                if may_lift[list(TRIPOD_GROUPS[front])].all():
                    s.start_stage = 2
                    s.start_front = front
                    self._lift(s, sorted(TRIPOD_GROUPS[front]), 0.5)
            elif inside:
                rest = [k for k in sorted(inside[0]) if not air[k]]
                if may_lift[rest].all():
                    s.start_stage = 2
                    s.start_front = TRIPOD_GROUPS.index(inside[0])
                    self._lift(s, rest, 0.5)
            else:
                s.start_stage = 1
            return True
        if s.start_stage == 1:                  # the start's swings land first
            front = int(np.argmax([sum(r[k] for k in t) for t in TRIPOD_GROUPS]))
            if not air.any() and may_lift[list(TRIPOD_GROUPS[front])].all():
                s.start_stage = 2
                s.start_front = front
                self._lift(s, sorted(TRIPOD_GROUPS[front]), 0.5)
            return True
        if s.start_stage == 2:                  # the front tripod's half swing; then the rear lifts
            rear = sorted(TRIPOD_GROUPS[1 - s.start_front])
            if not air.any() and may_lift[rear].all():
                self._lift(s, rear, 1.0)
                s.start_stage = 3
            return True
        return False

    def _lift(self, s: FreeState, legs, span: float) -> None:
        """Legs lift (in place): a swing of ``span`` x swing_distance from where they stand."""
        legs = list(legs)
        s.modes[legs] = SWING
        s.progress = _with(s.progress, legs, 0.0)
        s.span = _with(s.span, legs, span)
        s.lift = _with(s.lift, legs, s.feet[legs])      # z: where the foot stood
        s.lift_unknown = _with(s.lift_unknown, legs, False)
        s.rising, s.falling, s.just_landed = (tuple(False if k in legs else v for k, v in enumerate(flags))
                                              for flags in (s.rising, s.falling, s.just_landed))
        s.lru = tuple(k for k in s.lru if k not in legs) + tuple(legs)

    def _stable_without(self, feet: np.ndarray, air: list, touching: np.ndarray, k: int, posture) -> bool:
        """The stability check of a lift (4.2.2) counting only the feet that touch: leg ``k``
        lifting leaves the centre of mass (the posture's x, y) inside the polygon of the other
        stance feet that touch (three or more)."""
        legs = [j for j in range(LEG_COUNT) if j != k and not air[j] and touching[j]]
        if len(legs) < 3:
            return False
        com = (0.0, 0.0) if posture is None else (posture.x, posture.y)
        return points_margin(feet[legs, :2].tolist(), com) > 0.0

    def _touchdown(self, s: FreeState, feet: np.ndarray, new: np.ndarray, prog_new: np.ndarray,
                   swinging: np.ndarray, contact, lag: int = 0) -> np.ndarray:
        """A swing's end with foot contact (issue 12); in place on ``s`` and ``new``; returns the
        legs that touch down this cycle. The contacts are of the feet as commanded ``lag``
        cycles before the last (``Footing.lag``; 0: the last cycle's).

        * A foot that touches in the descending half of its swing (an obstacle) or while searching
          lands where it is: at the height it was commanded to in the cycle the contact is of
          (a contact measured before that, of the stance it lifted from or of its ascent, is
          no touchdown).
        * A swing at its nominal end without contact keeps descending below the ground, by
          foot_height per min_swing_cycles, up to ``search_depth``; with late contacts a step
          deeper only from where a contact has seen it free or while it takes the foot no more
          than ``contact_overshoot`` below that (``_unseen_descent``).
        * Deeper without ground (a hole): the leg lifts again and tries a foothold nearer home
          (half the swing), ``foothold_retries`` times; then it gives up its step and stays in the
          air at the lift height (restricted), never set down without ground."""
        p = self.params
        # (not copied for the cycle: changed here)
        s.tries, s.gave_up, s.span, s.lift = s.tries.copy(), s.gave_up.copy(), s.span.copy(), s.lift.copy()
        c = np.asarray(contact, dtype=bool)
        of = s.count - lag                                    # the cycle the contacts are of
        armed = np.array([of >= a for a in _armed(s)])
        early = swinging & c & armed
        new[early] = feet[early]                              # where it touched
        if lag and early.any():                               # ... as commanded then
            new[early, 2] = np.array(_seen_heights(s, lag))[early]
        held = swinging & s.gave_up & ~early                  # no foothold found: stays up
        new[held] = feet[held]
        # A given-up step is tried again once the leg has been held ``search_wait`` cycles (the
        # body and the ground under the foot may have moved; its neighbours cannot lift while it
        # is up, so held for good it stalls the walk): a new swing from where it is held, half
        # as long, with its retries afresh. Over a real hole it is given up again: never stood on.
        s.held = np.where(held, s.held + 1, 0)
        again = held & (s.held > p.search_wait)
        if again.any():
            s.gave_up[again] = False
            s.held[again] = 0
            s.tries[again] = 0
            s.span[again] = 0.5
            s.lift[again] = feet[again]
            prog_new[again] = 0.0
        ended = swinging & ~early & ~s.gave_up & (prog_new >= 1.0 - 1e-12)
        # At the nominal ground the foot waits ``search_wait`` cycles for its contact (the servos
        # lag the command and a contact arrives late: descending at once overshot into the ground,
        # by a cycle's search for every cycle of latency), then searches down past it.
        s.waited = np.where(ended, s.waited + 1, 0)
        deeper = ended & s.searching & (s.waited > p.search_wait)
        step = p.foot_height / max(p.min_swing_cycles, 1.0)
        if lag:             # no deeper than a contact has seen it free (``_unseen_descent``)
            seen = np.array(_seen_heights(s, lag))
            unseen = deeper & (seen - feet[:, 2] > 1e-12) & (seen - (feet[:, 2] - step) > p.contact_overshoot + 1e-12)
            new[unseen, 2] = feet[unseen, 2]
            deeper &= ~unseen
        new[deeper, 2] = feet[deeper, 2] - step
        hole = deeper & (new[:, 2] < self.ground_z - p.search_depth - 1e-12)
        s.searching = (s.searching | ended) & ~early & ~hole
        retry = hole & (s.tries < p.foothold_retries)
        give_up = hole & ~retry
        if retry.any():             # lift again: a swing half as long from the same lift point
            s.tries[retry] += 1
            s.span[retry] = s.span[retry] * 0.5
            new[retry, 2] = self.ground_z - p.search_depth
            s.lift[retry, 2] = new[retry, 2]
            prog_new[retry] = 0.0
        if give_up.any():           # no foothold: the leg is held up, restricted (its step given up)
            s.gave_up |= give_up
            new[give_up, 2] = self.ground_z + p.foot_height
        prog_new[s.searching | s.gave_up] = 1.0
        s.gave_up &= ~early
        return early

    @staticmethod
    def _check_order(s: FreeState, r: list, priority: str) -> Sequence[int]:
        """Legs in the order they are checked for a swing: least recently swung first (4.5.4),
        legs 1..6, or the most restricted first (ties: least recently swung first)."""
        if priority == 'lru':
            return s.lru
        if priority == 'fixed':
            return range(LEG_COUNT)
        rank = {k: i for i, k in enumerate(s.lru)}
        return sorted(range(LEG_COUNT), key=lambda k: (-r[k], rank[k]))

    def _landing(self, s: FreeState, posture, clamp: bool = True, centred: bool = False) -> list:
        """Touch-down point (x, y; on the ground) of each leg's swing: ``swing_distance`` (times
        the foot's share of the fastest foot's speed) from its lift point along its direction of
        travel (4.5.3), pulled back to within ``reach`` of home (``clamp``, the landing clamp rule).

        ``centred`` (with foot contact): a swing's first try lands half that ahead of home
        instead, so the stance stroke stays centred on home. Blind, a leg lifts as its neighbours
        land and its stance stroke is as long as its swing; with contact it waits (the lift rule,
        the search) while the body walks on, every stroke grows longer than its swing, and landing
        from the lift point walked the strokes backwards: on flat MuJoCo ground they ended 25-80
        mm behind home, the support polygon behind the centre of mass (rocking on two feet)."""
        d = self.params.swing_distance
        home = self._home_rows
        target = []
        for (lx, ly, _), (ux, uy, _), (hx, hy, _), share, span, tries in zip(
                s.lift.tolist(), s.direction.tolist(), home, s.share.tolist(), s.span.tolist(), s.tries.tolist()):
            if centred and tries == 0:
                half = d * share * (span if span < 1.0 else 0.5)
                target.append((hx + ux * half, hy + uy * half))
            else:
                length = d * share * span
                target.append((lx + ux * length, ly + uy * length))
        if not clamp:
            return target
        off = [(x - h[0], y - h[1]) for (x, y), h in zip(target, home)]
        dist = [_hypot(x, y) for x, y in off]
        for k, ((ox, oy), dk) in enumerate(zip(off, dist)):
            if dk > self.reach:
                f = self.reach / dk
                target[k] = (home[k][0] + ox * f, home[k][1] + oy * f)
        if posture is not None:
            feet = np.array([(x, y, self.ground_z) for x, y in target])
            self._reachable_under_posture(feet, s.modes == SWING, posture)
            target = [(x, y) for x, y, _ in feet.tolist()]
        return target

    def _reachable_under_posture(self, target: np.ndarray, legs: np.ndarray, posture) -> None:
        """Under a body posture a leg's workspace moves: a landing point of ``legs`` the leg
        could not reach under ``posture`` is pulled back towards home (bisection, in place) to
        the furthest point it can reach, so a swing never descends out of reach."""
        if not legs.any():
            return
        reach = inverse_kinematics(posture.feet_in_body(target), self.model).reachable
        bad = legs & ~reach
        if not bad.any():
            return
        lo, hi = np.zeros(LEG_COUNT), np.ones(LEG_COUNT)
        span = target - self.home
        for _ in range(_LANDING_BISECTIONS):
            mid = 0.5 * (lo + hi)
            trial = self.home + span * mid[:, None]
            ok = inverse_kinematics(posture.feet_in_body(trial), self.model).reachable
            lo = np.where(ok, mid, lo)
            hi = np.where(ok, hi, mid)
        target[bad] = (self.home + span * lo[:, None])[bad]

    def _progress_from_height(self, height: np.ndarray) -> np.ndarray:
        """A swing taken over from another gait: where Eq. 14 puts its height, on the descending
        half (it lands as soon as it can); a swing foot on the ground starts a new swing."""
        a = self.params.foot_height
        h = np.clip(np.asarray(height, dtype=float) / a, 0.0, 1.0) if a > 0 else \
            np.zeros(LEG_COUNT)
        prog = 1.0 - np.arcsin(h) / math.pi
        prog[h <= 1e-9] = 0.0
        return prog


__all__ = ['FreeGait', 'HOLDS', 'DEFAULT_NEAR_BAND', 'DEFAULT_REACH']
