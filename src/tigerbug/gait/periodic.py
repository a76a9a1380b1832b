"""The periodic fixed gaits (thesis 4.2.1, 4.3.1, 5.2, 6.1.1): one generator, three parameter sets.

A periodic gait is a duty factor beta (Eq. 10: beta = t_stance / (t_stance + t_swing)) and one phase
offset per leg. With the gait phase Phi, leg k's phase is ``(Phi + offset_k) mod 1``: the leg is in
stance while its phase is below beta and in swing for the rest of the cycle. "This algorithm can
also be easily adapted to any other gait style through simple variable changes" (6.1.1):

    tripod  beta 1/2  legs 1,3,5 swing together, then 2,4,6            (the thesis' fixed gait)
    ripple  beta 2/3  one leg lifts every 1/6 cycle, two legs in the air at a time (1,3,5,2,6,4)
    wave    beta 5/6  one leg at a time, a wave around the body from posterior to anterior (1..6)

No two neighbours are ever scheduled in the air together, so at least three legs are in stance.

Timing ("switched between stance and swing based on a fixed amount of differential change", 6.1.1):
the phase advances with the distance the feet travel, so a stance stroke is ``stride_length``
long -- ``dPhi = travel * beta / stride_length`` per cycle, ``travel`` the largest foot motion at
the home stance this cycle. Bounds: a swing takes at least ``min_swing_cycles`` (a command faster
than that is the controller's to cap, see ``max_travel_per_cycle``) and at most
``max_swing_cycles`` cycles, so a slow walk steps with shorter strides instead of crawling through
the air.

Each cycle (``step``): stance feet move with the ground (rigidly, opposite the body's motion,
``BodyStep.ground_motion``); swing feet follow the Eq. 14 sine arch (``tigerbug.gait.swing``) to a
touch-down point re-aimed every cycle so that the next stance stroke, at the current command, is
centred on the leg's home position (the middle of its workspace). Speed and direction may change
at any point of the cycle. A zero ``BodyStep`` stops the walk: legs in the air finish their swing
(the phase runs on at the slowest rate until they are down), no leg lifts, then the gait idles
with all six feet on the ground until the next non-zero step.

Built from any feet and modes (a gait switch mid-walk, or standing): legs in the air continue
their swing from where they are; the phase is chosen to match the current modes as well as
possible. Where the modes do not fit the new pattern, the pattern takes over leg by leg: a leg
lifts only while both its neighbours are on the ground (late, and on a quicker swing, if it has to
wait), so the transition also never has two neighbours in the air.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..model import LEG_COUNT, TIGERBUG, RobotModel
from ..workspace import home_feet
from .base import STANCE, SWING, BodyStep, Footing, GaitBase, GaitOutput, GaitParams, LegsState, leg_state
from .swing import swing_rows

_ANTERIOR = np.array([(k + 1) % LEG_COUNT for k in range(LEG_COUNT)])     # 0-based: leg k+1
_POSTERIOR = np.array([(k - 1) % LEG_COUNT for k in range(LEG_COUNT)])
_ANTERIOR_L, _POSTERIOR_L = _ANTERIOR.tolist(), _POSTERIOR.tolist()
_EPS = 1e-9
#: A leg that lifts late swings over at least this fraction of its nominal swing window.
MIN_LATE_SWING = 0.5


@dataclass(frozen=True)
class PeriodicPattern:
    """A periodic gait: duty factor beta (Eq. 10) and leg phase offsets (index 0 = leg 1)."""
    name: str
    duty_factor: float
    offsets: tuple[float, ...]

    def __post_init__(self):
        if not 0.0 < self.duty_factor < 1.0:
            raise ValueError(f'duty factor must be in (0, 1), got {self.duty_factor}')
        if len(self.offsets) != LEG_COUNT:
            raise ValueError(f'need {LEG_COUNT} phase offsets, got {len(self.offsets)}')

    @classmethod
    def from_lift_order(cls, name: str, duty_factor: float, lift_at: Sequence[float]) -> 'PeriodicPattern':
        """A pattern from the gait phase at which each leg lifts off (index 0 = leg 1)."""
        return cls(name, duty_factor, tuple((duty_factor - t) % 1.0 for t in lift_at))

    def leg_phases(self, phi: float) -> np.ndarray:
        """Phase of every leg (0..1) at gait phase ``phi``."""
        return (phi + np.asarray(self.offsets)) % 1.0

    def scheduled_modes(self, phi: float) -> np.ndarray:
        """STANCE / SWING of every leg at gait phase ``phi``."""
        return (self.leg_phases(phi) >= self.duty_factor - _EPS).astype(np.uint8)


def _sequence(order: Sequence[int]) -> list[float]:
    """Lift-off phase of each leg when the legs of ``order`` (1-based) lift one every 1/6 cycle."""
    lift = [0.0] * LEG_COUNT
    for i, leg in enumerate(order):
        lift[leg - 1] = i / LEG_COUNT
    return lift


TRIPOD = PeriodicPattern.from_lift_order('tripod', 0.5, [0.0, 0.5, 0.0, 0.5, 0.0, 0.5])
RIPPLE = PeriodicPattern.from_lift_order('ripple', 2.0 / 3.0, _sequence([1, 3, 5, 2, 6, 4]))
WAVE = PeriodicPattern.from_lift_order('wave', 5.0 / 6.0, _sequence([1, 2, 3, 4, 5, 6]))
PATTERNS = {p.name: p for p in (TRIPOD, RIPPLE, WAVE)}


@dataclass
class PeriodicState(LegsState):
    """A periodic gait's state between cycles (``feet``, ``modes``... of ``LegsState``). The legs'
    swing bookkeeping, read and written only by the gait's own cycle, is kept in plain floats
    (rows are replaced, never changed in place, so a shallow copy of a list copies the state)."""
    start: list[list[float]]    # (6, 3) swing start (body frame)
    target: list[list[float]]   # (6, 3) swing touch-down target
    progress: list[float]       # (6,) swing time progress 0..1
    span: list[float]           # (6,) phase span each leg in the air swings over
    amp: list[float]            # (6,) swing apex
    last_swung: list[float]     # (6,) index of the swing window each leg last swung in
    phi: float                  # gait phase (not wrapped)
    phase_out: np.ndarray       # (6,) leg phases 0..1
    fresh: bool                 # the phase is still to be fitted to the first walk's direction

    def copy(self) -> PeriodicState:
        return PeriodicState(self.feet.copy(), self.modes.copy(), self.body_moved, self.walking,
                             list(self.start), list(self.target), list(self.progress), list(self.span),
                             list(self.amp), list(self.last_swung), self.phi, self.phase_out, self.fresh)


class PeriodicGait(GaitBase[PeriodicState]):
    """The periodic gait generator (see the module docstring). Implements ``tigerbug.gait.base.Gait``."""

    def __init__(self, pattern: PeriodicPattern | str, feet: np.ndarray, modes: Sequence[int],
                 params: GaitParams | None = None, model: RobotModel = TIGERBUG, *,
                 ground_z: float | None = None, phase: float | None = None):
        if isinstance(pattern, str):
            pattern = PATTERNS[pattern]
        feet, modes = leg_state(feet, modes)
        self.pattern = pattern
        self.name = pattern.name
        self.model = model
        stance = modes == STANCE
        if ground_z is None:
            ground_z = float(np.median(feet[stance, 2])) if np.any(stance) else float(home_feet(model)[0, 2])
        super().__init__(params, ground_z)
        self.home = home_feet(model, self.ground_z)
        self._offsets = np.asarray(pattern.offsets, dtype=float)
        self._offset_list = self._offsets.tolist()
        self._home_rows = self.home.tolist()
        self._motion_cache: tuple | None = None           # (step, home motion, travel): _home_motion
        self._aim_cache: tuple | None = None              # (home motion, dphi, aim): _aim
        feet[stance, 2] = self.ground_z                  # stance feet are on the ground

        target = feet.copy()                             # swing touch-down target
        for k in np.flatnonzero(~stance):                # continue swings from where they are
            target[k] = self.home[k]
        self.converged_cycle = 0
        # The phase: fitted to the modes now, fitted again to the stance feet's positions along
        # their strokes once the first step shows which way the body walks (unless given).
        phi = self._best_phase(feet, modes) if phase is None else float(phase)
        last_swung, span = self._phase_state(phi, modes)
        self._s = PeriodicState(feet, modes, BodyStep(), False, start=feet.tolist(), target=target.tolist(),
                                progress=[0.0] * LEG_COUNT, span=span.tolist(),
                                amp=[float(self.params.foot_height)] * LEG_COUNT, last_swung=last_swung.tolist(),
                                phi=phi, phase_out=self.pattern.leg_phases(phi), fresh=phase is None)

    # ---- the Gait protocol (feet, modes, body_moved, walking, set_params: GaitBase) ----
    @property
    def phase(self) -> float:
        """The gait phase Phi in [0, 1)."""
        return self._s.phi % 1.0

    @property
    def pattern_name(self) -> str:
        """Periodic pattern the legs follow ("" while standing)."""
        return self.name if self.walking else ''

    def _output(self, s: PeriodicState) -> GaitOutput:
        return GaitOutput(s.feet.copy(), s.modes.copy(), np.zeros(LEG_COUNT), s.phase_out.copy())

    # ---- timing ----
    def phase_bounds(self) -> tuple[float, float]:
        """Slowest and fastest phase advance per cycle (from max/min_swing_cycles)."""
        p, swing = self.params, 1.0 - self.pattern.duty_factor
        return swing / max(p.max_swing_cycles, 1.0), swing / max(p.min_swing_cycles, 1.0)

    def max_travel_per_cycle(self) -> float:
        """Largest foot travel per cycle (m) for which a swing still takes min_swing_cycles."""
        return self.params.stride_length * self.phase_bounds()[1] / self.pattern.duty_factor

    def foot_travel(self, body_step: BodyStep) -> np.ndarray:
        """Horizontal travel of each home foot this cycle (m), (6,)."""
        moved = body_step.ground_motion(self.home) - self.home
        return np.hypot(moved[:, 0], moved[:, 1])

    # ---- one algorithm cycle ----
    # step(body_step, commanded): GaitBase. ``commanded`` (default: the same) is the step that was
    # asked for before the controller scaled it down to keep the feet in reach: the legs keep its
    # pace (phase, swings, touch-down points), so a foot at the edge of its workspace still gets
    # to swing while the body slows or waits.
    def _advance(self, s0: PeriodicState, body_step: BodyStep, commanded: BodyStep | None = None,
                 posture=None, footing: Footing | None = None) -> PeriodicState:
        """The state after one cycle from ``s0`` (pure; the posture does not matter here).

        Six legs: the cycle runs on plain floats, leg by leg (at this size a numpy call's
        overhead would be most of its cost), the horizontal distances ``np.hypot``'s (C hypot, as
        ``abs(complex(x, y))`` computes it); the new
        state's arrays are built at the end."""
        p = self.params
        beta = self.pattern.duty_factor
        if not body_step.is_finite():
            body_step = BodyStep()
        if commanded is None or not commanded.is_finite():
            commanded = body_step
        moving = not body_step.is_zero()
        walking = moving or not commanded.is_zero()
        feet, modes = s0.feet.tolist(), s0.modes.tolist()
        start, target = list(s0.start), list(s0.target)          # rows are replaced, not changed
        progress, span, amp, last_swung = list(s0.progress), list(s0.span), list(s0.amp), list(s0.last_swung)
        swing_legs = [k for k in range(LEG_COUNT) if modes[k] == SWING]
        any_swinging = bool(swing_legs)
        lo, hi = self.phase_bounds()
        phi0 = s0.phi
        fresh = s0.fresh
        ground_z = self.ground_z
        # the ground's motion at each home foot (commanded.ground_motion(home) - home) and the
        # farthest of them: the same as in the last cycle while the command stays
        home_motion, travel = self._home_motion(commanded)
        if fresh and walking:                             # now the direction is known: re-fit
            phi0 = self._best_phase(s0.feet, s0.modes, np.array(home_motion))
            last_swung, span = (a.tolist() for a in self._phase_state(phi0, s0.modes))
            fresh = False

        # Phase advance: by distance (a stroke is stride_length), bounded by the swing times.
        if walking:
            dphi = min(max(travel * beta / max(p.stride_length, _EPS), lo), hi)
        elif any_swinging:
            dphi = lo                                     # stopping: finish the swings
        else:
            dphi = 0.0                                    # standing: the gait idles
        phi = phi0 + dphi
        if dphi > 0.0:
            fresh = False

        # Stance feet move with the ground, rigidly (the body moves over them), onto the ground.
        # All rows: the swing feet's rows are set below (the Eq. 14 arch), whatever they held.
        if moving and len(swing_legs) < LEG_COUNT:
            feet = body_step.ground_motion_rows(feet)
        feet = [[x, y, ground_z] for x, y, _ in feet]

        # Touch-down points: the next stance stroke centred on home (at this command and rate):
        # home - 0.5 * stroke, stroke = home_motion * beta / dphi.
        aim = self._aim(home_motion, dphi if walking else 0.0)

        # Swing feet: progress on the Eq. 14 arch towards the (rate-limited) touch-down point.
        if any_swinging:
            du_lo, du_hi = 1.0 / max(p.max_swing_cycles, 1.0), 1.0 / max(p.min_swing_cycles, 1.0)
            max_move = 2.0 * max(p.step_length, 1e-4)     # a target moves smoothly, never jumps
            for k in swing_legs:
                ddx, ddy = aim[k][0] - target[k][0], aim[k][1] - target[k][1]
                try:
                    dist = abs(complex(ddx, ddy))         # = np.hypot (C hypot)
                except OverflowError:                     # beyond the largest float: np.hypot's inf
                    dist = math.inf
                # min(progress + min(max(du, du_lo), du_hi), 1) and min(1, max_move / max(dist, eps))
                # written out, without a builtin call each
                du = dphi / span[k]
                du = du_lo if du_lo > du else du
                u = progress[k] + (du_hi if du_hi < du else du)
                progress[k] = 1.0 if 1.0 < u else u
                scale = max_move / (_EPS if _EPS > dist else dist)
                scale = scale if scale < 1.0 else 1.0
                t = target[k]
                target[k] = [t[0] + ddx * scale, t[1] + ddy * scale, ground_z]
            arcs = swing_rows([start[k] for k in swing_legs], [target[k] for k in swing_legs],
                              [progress[k] for k in swing_legs], [amp[k] for k in swing_legs],
                              [ground_z] * len(swing_legs))
            for k, arc in zip(swing_legs, arcs):
                if progress[k] >= 1.0 - _EPS:             # landed
                    feet[k] = list(target[k])
                    modes[k] = STANCE
                else:
                    feet[k] = list(arc)

        # Lift-off: a stance leg whose swing window has come lifts if both neighbours are down:
        # in stance, and their touchdown complete (``Footing``: not just commanded, issue 18).
        psi = [phi + o for o in self._offset_list]
        waiting = False
        if walking:
            down = None if footing is None else footing.down.tolist()
            for k, psi_k in enumerate(psi):
                if modes[k] != STANCE:
                    continue                             # in the air
                frac = psi_k - math.floor(psi_k)
                window = float(math.floor(psi_k - beta + _EPS))   # the same tolerance as ``frac``
                if not (frac >= beta - _EPS and last_swung[k] < window):
                    continue                             # not due
                ant, post = _ANTERIOR_L[k], _POSTERIOR_L[k]
                if modes[ant] != STANCE or modes[post] != STANCE:
                    continue
                if down is not None and not (down[ant] and down[post]):
                    waiting = True                       # a neighbour's touchdown is not complete
                    continue
                modes[k] = SWING
                start[k] = list(feet[k])
                target[k] = list(aim[k])
                amp[k] = float(p.foot_height)
                last_swung[k] = window
                late = frac - beta
                if late <= dphi + _EPS:                  # on time: the swing is timed from phase beta
                    span[k] = 1.0 - beta
                    progress[k] = max(late, 0.0) / span[k]
                    feet[k] = list(swing_rows([start[k]], [target[k]], [progress[k]], [amp[k]], [ground_z])[0])
                else:                                    # late (a transition): a quicker swing
                    span[k] = max(1.0 - frac, MIN_LATE_SWING * (1.0 - beta))
                    progress[k] = 0.0
        if waiting:
            # The schedule waits for the touchdown (the phase holds this cycle; swings go on): a
            # lift delayed by the lift rule is not made up by the next leg lifting later still
            # (at the fastest swing a wave gait would fall a little further behind at every step
            # until a leg missed its window for good).
            phi = phi0
            psi = [phi + o for o in self._offset_list]
        return PeriodicState(np.array(feet), np.array(modes, dtype=np.uint8),
                             body_step if moving else BodyStep(), walking,
                             start=start, target=target, progress=progress, span=span, amp=amp,
                             last_swung=last_swung,
                             phi=phi, phase_out=np.array([x % 1.0 for x in psi]),   # = pattern.leg_phases(phi)
                             fresh=fresh)

    def _home_motion(self, commanded: BodyStep) -> tuple[list[tuple[float, float, float]], float]:
        """The ground's motion at each home foot in the commanded step, (6,) rows, and the largest
        horizontal one (m); kept for the next cycle (a command held is the same step)."""
        dx, dy, dyaw = commanded.dx, commanded.dy, commanded.dyaw
        # with the zeros' signs: a -0.0 step may round a coordinate's zero differently
        key = (dx, dy, dyaw, math.copysign(1.0, dx), math.copysign(1.0, dy), math.copysign(1.0, dyaw))
        cached = self._motion_cache
        if cached is not None and cached[0] == key:
            return cached[1], cached[2]
        # commanded.ground_motion_rows(home) - home, in one pass
        c, s = math.cos(dyaw), math.sin(dyaw)
        motion = []
        for hx, hy, hz in self._home_rows:
            px, py = hx - dx, hy - dy
            motion.append(((c * px + s * py) - hx, (-s * px + c * py) - hy, hz - hz))
        try:
            travel = max([abs(complex(m[0], m[1])) for m in motion])     # np.hypot's values (C hypot)
        except OverflowError:                             # beyond the largest float: np.hypot's inf
            travel = math.inf
        self._motion_cache = (key, motion, travel)
        return motion, travel

    def _aim(self, home_motion: list[tuple[float, float, float]], dphi: float) -> list[list[float]]:
        """The touch-down points: the next stance stroke centred on home (at this command and
        rate), home - 0.5 * stroke with stroke = home_motion * beta / dphi; home while not walking
        (``dphi`` 0). Kept for the next cycle (rows are copied, never changed)."""
        cached = self._aim_cache
        if cached is not None and cached[0] is home_motion and cached[1] == dphi:
            return cached[2]
        home, ground_z = self._home_rows, self.ground_z
        if dphi > 0.0:
            k_stroke = self.pattern.duty_factor / dphi
            aim = [[hx - 0.5 * (mx * k_stroke), hy - 0.5 * (my * k_stroke), ground_z]
                   for (hx, hy, _), (mx, my, _) in zip(home, home_motion)]
        else:
            aim = [[hx, hy, ground_z] for hx, hy, _ in home]
        self._aim_cache = (home_motion, dphi, aim)
        return aim

    def _committed(self, s: PeriodicState) -> None:
        if self.converged_cycle == 0 and s.walking and self.in_sync():
            self.converged_cycle = self.cycle

    # ---- helpers ----
    def in_sync(self) -> bool:
        """The legs' modes are those the pattern schedules (within one cycle's phase)."""
        lo, hi = self.phase_bounds()
        tol = max(hi, 1e-6)
        phi, modes = self._s.phi, self._s.modes
        for k in range(LEG_COUNT):
            psi = phi + self._offsets[k]
            frac = psi - math.floor(psi)
            near_edge = (abs(frac - self.pattern.duty_factor) < tol or frac < tol or frac > 1.0 - tol)
            if not near_edge and modes[k] != (frac >= self.pattern.duty_factor):
                return False
        return True

    def _phase_state(self, phi: float, modes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For gait phase ``phi`` and the legs' actual ``modes``: the index of the swing window
        each leg has last swung in, and the phase span each leg now in the air swings over."""
        beta = self.pattern.duty_factor
        psi = phi + self._offsets
        frac = psi - np.floor(psi)
        window = np.floor(psi - beta + _EPS)             # index of each leg's latest swing window
        in_window = frac >= beta - _EPS
        stance = modes == STANCE
        # A leg in stance inside its window has not swung there yet: it may still lift (late).
        last_swung = np.where(stance & in_window, window - 1, window)
        remaining = np.where(in_window, 1.0 - frac, 1.0 - beta)
        span = np.maximum(remaining, MIN_LATE_SWING * (1.0 - beta))
        span[stance] = 1.0 - beta
        return last_swung, span

    def _best_phase(self, feet: np.ndarray, modes: np.ndarray, motion: np.ndarray | None = None) -> float:
        """The gait phase whose schedule fits the legs best.

        Legs in the air should be in their swing window (early in it: their swing restarts).
        A stance leg's phase should match where its foot is along its stroke: with ``motion``
        (the ground's motion at each home foot, (6, 3)) the foot's offset from home along it
        gives the phase; without, every stance leg counts as mid-stroke. A leg scheduled to lift
        before its stroke is used up costs little (a short stroke); one scheduled to lift after
        the stroke's end costs much (its foot would leave the stroke, maybe the workspace)."""
        beta = self.pattern.duty_factor
        stance = modes == STANCE
        est = np.full(LEG_COUNT, 0.5 * beta)
        if motion is not None:
            n = np.hypot(motion[:, 0], motion[:, 1])
            ok = n > 1e-12
            along = np.zeros(LEG_COUNT)
            along[ok] = np.einsum('ij,ij->i', (feet - self.home)[ok, :2], motion[ok, :2]) / n[ok]
            est = beta * np.clip(0.5 + along / max(self.params.stride_length, 1e-6), 0.0, 1.0)
        best, best_cost = 0.0, math.inf
        for i in range(120):                 # 1/120 of a cycle: every pattern boundary is on the grid
            phi = i / 120.0
            frac = self.pattern.leg_phases(phi)
            sched = frac >= beta - _EPS
            elapsed = np.where(sched, (frac - beta) / (1.0 - beta), 0.0)
            overrun = np.where(sched, 0.0, np.maximum(est - frac, 0.0) / beta)
            cost = (1000.0 * np.count_nonzero(~stance & ~sched)        # in the air, due on the ground
                    + float(np.sum(elapsed[~stance]))                  # swings restart late in the window
                    + 100.0 * float(np.sum(overrun[stance]))           # strokes longer than a stride
                    + 1.0 * float(np.sum(elapsed[stance])))            # stance legs lifting late
            if cost < best_cost - 1e-12:
                best, best_cost = phi, cost
        return best


def make_periodic(name: str, feet, modes, params: GaitParams | None = None,
                  model: RobotModel = TIGERBUG, **kw) -> PeriodicGait:
    """A periodic gait by pattern name (``tripod``, ``ripple``, ``wave``)."""
    return PeriodicGait(PATTERNS[name], feet, modes, params, model, **kw)


__all__ = ['PeriodicPattern', 'PeriodicGait', 'TRIPOD', 'RIPPLE', 'WAVE', 'PATTERNS', 'make_periodic',
           'MIN_LATE_SWING']
