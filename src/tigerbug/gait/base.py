"""What every gait shares: leg modes, the per-cycle body motion command, the gait's output.

Frames: foot positions are in the *neutral body frame* (base_link of the body at its neutral
posture, i.e. before the posture of ``tigerbug.body.BodyPose`` is applied), in metres. A stance foot
is on the ground; each cycle the body moves by ``BodyStep`` so stance feet move the opposite way
in this frame. The gait controller applies the posture on top, then the inverse kinematics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, ClassVar, Generic, Protocol, TypeVar, runtime_checkable

import numpy as np

from ..config import parameter
from ..model import LEG_COUNT
from ..support import float_points_margin
from .free_rules import FreeRules

if TYPE_CHECKING:
    from ..body import BodyPose

STANCE = 0          # GaitState.STANCE
SWING = 1           # GaitState.SWING


def leg_state(feet, modes) -> tuple[np.ndarray, np.ndarray]:
    """Validated copies of a gait's starting state: feet (6, 3) finite, modes (6,) STANCE/SWING."""
    feet = np.array(feet, dtype=float).reshape(LEG_COUNT, 3)
    modes = np.array(modes, dtype=np.uint8).reshape(LEG_COUNT)
    if not np.all(np.isfinite(feet)):
        raise ValueError('feet must be finite')
    if not np.all((modes == STANCE) | (modes == SWING)):
        raise ValueError('modes must be STANCE (0) or SWING (1)')
    return feet, modes


@dataclass(frozen=True)
class BodyStep:
    """The body's motion over one algorithm cycle, base_link: dx, dy (m) and dyaw (rad).

    The gait controller makes it from cmd_vel / rate_hz, capped at ``step_length`` (the thesis'
    "differential leg motion")."""
    dx: float = 0.0
    dy: float = 0.0
    dyaw: float = 0.0

    def is_zero(self) -> bool:
        return self.dx == 0.0 and self.dy == 0.0 and self.dyaw == 0.0

    def is_finite(self) -> bool:
        return math.isfinite(self.dx) and math.isfinite(self.dy) and math.isfinite(self.dyaw)

    def ground_motion(self, feet: np.ndarray) -> np.ndarray:
        """Where points fixed on the ground are seen after the body made this step (n, 3):
        p' = Rz(-dyaw) (p - d). Plain floats: a handful of points, where numpy's per-call cost
        would dominate."""
        return np.array(self.ground_motion_rows(np.asarray(feet, dtype=float).tolist())).reshape(-1, 3)

    def ground_motion_rows(self, rows) -> list[tuple[float, float, float]]:
        """``ground_motion`` of a sequence of (x, y, z) points, as tuples."""
        c, s = math.cos(self.dyaw), math.sin(self.dyaw)
        dx, dy = self.dx, self.dy
        out = []
        for x, y, z in rows:
            px, py = x - dx, y - dy
            out.append((c * px + s * py, -s * px + c * py, z))
        return out


@dataclass
class GaitParams:
    """Gait parameters (node parameters of the same names); may change between cycles."""
    # the cap of the stance motion: the thesis' "differential leg motion"
    step_length: float = parameter(0.006, 'm per cycle: cap of a foot\'s stance motion per cycle',
                                   min=0.0005, max=0.02)
    # through the workspace centre
    stride_length: float = parameter(0.05, 'm: stance stroke of the fixed gaits', min=0.005, max=0.12)
    swing_distance: float = parameter(0.06, 'm: swing length of the free gait (Eq. 14)', min=0.01, max=0.15)
    foot_height: float = parameter(0.03, 'm: swing apex above the ground (Eq. 14 amp)', min=0.005, max=0.08)
    # 4.4.3
    max_restrictedness: float = parameter(0.9, 'free gait: R at which a stance leg swings', min=0.1, max=5.0)
    # 0.1 in the thesis
    smoothing: float = parameter(0.1, 'Eq. 12 smoothing (the value inside ln())', min=0.001, max=0.99)
    # The free gait with foot contact (Footing.contact; issue 12): a swing that has not touched
    # down at the nominal ground keeps descending this far; no ground by then: a hole
    search_depth: float = parameter(0.03, 'm: free gait with contact: how far below the nominal ground a swing '
                                    'that found no ground keeps descending before it takes it for a hole',
                                    min=0.0, max=0.1)
    foothold_retries: int = parameter(2, 'free gait with contact: over a hole the leg lifts and tries a foothold '
                                      'nearer home this many times, then gives up its step (stays in the air)',
                                      min=0, max=10)
    search_wait: int = parameter(6, 'free gait with contact: algorithm cycles a swing waits at the nominal ground '
                                 'for its contact (the servos\' lag and the sensor\'s latency: over DDS a contact '
                                 'arrives a cycle or more late) before it searches deeper', min=0, max=50)
    contact_overshoot: float = parameter(0.009, 'm: free gait with late foot contacts: a descending swing foot is '
                                         'sent at most this far (or one step, if more) below where a contact last '
                                         'saw it free', min=0.0, max=0.05)
    # Fixed gaits: bounds of a swing's duration in algorithm cycles (the gait controller sets them
    # from its min/max_swing_time and rate_hz). Shorter would be a snap; longer, a crawl in the air.
    min_swing_cycles: float = 8.0
    max_swing_cycles: float = 40.0
    # The free gait's rules beyond the thesis, one switch each (FreeRules.thesis(): the thesis').
    free_rules: FreeRules = field(default_factory=FreeRules)


@dataclass
class GaitOutput:
    """One cycle of a gait."""
    feet: np.ndarray                        # (6, 3) foot targets, neutral body frame, m
    modes: np.ndarray                       # (6,) uint8, STANCE / SWING
    restrictedness: np.ndarray = field(default_factory=lambda: np.zeros(LEG_COUNT))
    phase: np.ndarray = field(default_factory=lambda: np.full(LEG_COUNT, np.nan))


_ANTERIOR = np.array([(k + 1) % LEG_COUNT for k in range(LEG_COUNT)])     # 0-based: leg k+1
_POSTERIOR = np.array([(k - 1) % LEG_COUNT for k in range(LEG_COUNT)])


@dataclass(frozen=True)
class Footing:
    """What the gait controller knows of the feet on the ground when a cycle starts (issue 18
    point 4, the lift rule; issue 12, contact in the gait). Row k = leg k+1.

    ``down``: leg k's touchdown is complete -- it is in stance and its foot is on the ground and
    carrying: by foot contact where the controller has it, otherwise once the servo lag bounded
    from the commanded motion has passed (``tigerbug.control.touchdown``). A commanded touchdown
    is not yet a foot on the ground (the servos lag their command), so a leg may lift only while
    both its neighbours' touchdown is complete (``may_lift``); every gait keeps this rule.

    ``contact`` / ``force``: the measured foot contact (bool) and normal force (N) of this cycle,
    None when the controller is blind (no contacts, or they went stale). The fixed gaits ignore
    them (the thesis' control group); the free gait uses them (``tigerbug.gait.free``).

    ``lag``: the contacts describe the state the command of ``lag`` cycles before the last one
    could reflect (0: the last command's; over DDS a reading arrives cycles late, and the
    controller attributes it by its stamp, ``tigerbug.control.touchdown``)."""
    down: np.ndarray                        # (6,) bool
    contact: np.ndarray | None = None       # (6,) bool, None: blind
    force: np.ndarray | None = None         # (6,) N, None: not measured
    lag: int = 0                            # cycles (>= 0)

    @property
    def blind(self) -> bool:
        return self.contact is None

    def touching(self) -> np.ndarray:
        """(6,) bool: the feet that carry as far as is known: measured contact, or a stance foot
        whose touchdown is not complete yet (it has not had the chance to report); blind: all."""
        if self.contact is None:
            return np.ones(LEG_COUNT, dtype=bool)
        return np.asarray(self.contact, dtype=bool) | ~np.asarray(self.down, dtype=bool)

    def may_lift(self) -> np.ndarray:
        """(6,) bool: both neighbours' (anterior, posterior) touchdown is complete."""
        down = np.asarray(self.down, dtype=bool)
        return down[_ANTERIOR] & down[_POSTERIOR]


_ANY_LEG = np.ones(LEG_COUNT, dtype=bool)
_ANY_LEG.flags.writeable = False


def lift_allowed(footing: Footing | None) -> np.ndarray:
    """(6,) bool: the legs the lift rule lets lift this cycle (``Footing.may_lift``); every leg
    when there is no footing (a gait stepped on its own: its neighbours' modes alone decide)."""
    return _ANY_LEG if footing is None else footing.may_lift()


@dataclass
class LegsState:
    """What a gait carries from one algorithm cycle to the next. Each gait extends it with its
    own fields (a dataclass too); a transition copies it, advances the copy and returns it."""
    feet: np.ndarray                        # (6, 3) neutral body frame, m
    modes: np.ndarray                       # (6,) uint8, STANCE / SWING
    body_moved: BodyStep                    # the body's motion the stance feet made this cycle
    walking: bool                           # the cycle was a walk (a non-zero command)

    def copy(self):
        """A copy whose arrays can be changed without touching this state."""
        return replace(self, **{k: v.copy() for k, v in self.__dict__.items()
                                if isinstance(v, np.ndarray)})


S = TypeVar('S', bound=LegsState)


@dataclass
class GaitTransition(Generic[S]):
    """One algorithm cycle computed but not yet taken: the gait's next ``state`` and its
    ``output``. ``Gait.commit`` takes it; until then the gait is unchanged (so a caller may try
    several steps and keep one). A record, not changed once made (not frozen: a frozen dataclass
    is built field by field, and every cycle makes one)."""
    gait: object                            # the gait it was computed by
    before: LegsState                       # the state it starts from
    state: S                                # the state after the cycle
    output: GaitOutput


@runtime_checkable
class Gait(Protocol):
    """Everything the gait controller (``tigerbug.controller``) uses of a gait.

    Gaits are switched at run time by building the new one from the old one's ``feet`` and
    ``modes`` (no reset of the legs, ``tigerbug.gait.make_gait``). A cycle is a pure
    ``transition`` (no change to the gait) and an explicit ``commit``; ``step`` is both."""
    name: str
    params: GaitParams
    ground_z: float                         # z of the ground (the stance feet) in the neutral frame
    cycle: int                              # algorithm cycles committed since the gait started
    #: The gait fills GaitOutput.restrictedness (Eq. 13); else the controller computes it.
    reports_restrictedness: ClassVar[bool]

    @property
    def feet(self) -> np.ndarray: ...

    @property
    def modes(self) -> np.ndarray: ...

    @property
    def body_moved(self) -> BodyStep:
        """The BodyStep the stance feet really made in the last cycle."""
        ...

    @property
    def walking(self) -> bool:
        """The last cycle was a walk, or legs are still finishing their swing."""
        ...

    @property
    def pattern_name(self) -> str:
        """The leg pattern being walked (GaitState.pattern), '' while standing."""
        ...

    @property
    def converged_cycle(self) -> int:
        """Cycle at which the legs settled into the pattern (0: not yet)."""
        ...

    def set_params(self, params: GaitParams) -> None:
        """New parameters from the next cycle on."""
        ...

    def max_travel_per_cycle(self) -> float:
        """m: the fastest foot travel per cycle the gait's swings keep up with."""
        ...

    def transition(self, body_step: BodyStep, commanded: BodyStep | None = None,
                   posture: BodyPose | None = None, footing: Footing | None = None) -> GaitTransition:
        """The cycle in which the body moves by ``body_step``, without taking it. ``commanded``
        (default the same): the step asked for before the controller scaled it down to keep the
        feet in reach, whose pace the legs keep. ``posture``: the body posture the joint
        angles are taken under (None: neutral). ``footing``: which legs' touchdown is complete and
        the foot contacts (``Footing``); a leg lifts only if ``footing.may_lift()`` says so.
        None: a gait stepped on its own (``tigerbug.experiment.run_walk``), blind: a touchdown is
        complete once commanded, and a leg may lift in the very cycle its neighbours land (the
        thesis' gaits)."""
        ...

    def commit(self, transition: GaitTransition) -> GaitOutput:
        """Take a transition computed from the gait's current state (ValueError otherwise)."""
        ...

    def step(self, body_step: BodyStep, commanded: BodyStep | None = None,
             footing: Footing | None = None) -> GaitOutput:
        """``commit(transition(body_step, commanded, self.posture, footing))``."""
        ...


class GaitBase(Generic[S]):
    """The transition/commit mechanics shared by the gaits. A subclass sets ``name``, keeps its
    state (a ``LegsState`` subclass) in ``self._s`` and implements ``_advance`` (pure: the state
    after one cycle from a given state) and ``_output``; ``_committed`` is called after a commit."""
    name: str
    reports_restrictedness: ClassVar[bool] = False
    _s: S

    def __init__(self, params: GaitParams | None, ground_z: float):
        self.params = params if params is not None else GaitParams()
        self.ground_z = float(ground_z)
        self.cycle = 0
        #: The body posture (tigerbug.body.BodyPose) ``step`` takes the joint angles under;
        #: None: the neutral posture.
        self.posture: BodyPose | None = None

    @property
    def feet(self) -> np.ndarray:
        return self._s.feet.copy()

    @property
    def modes(self) -> np.ndarray:
        return self._s.modes.copy()

    @property
    def body_moved(self) -> BodyStep:
        return self._s.body_moved

    @property
    def walking(self) -> bool:
        return self._s.walking or bool(np.any(self._s.modes == SWING))

    def set_params(self, params: GaitParams) -> None:
        self.params = params

    def output(self) -> GaitOutput:
        """The output of the last cycle (of the starting state before the first)."""
        return self._output(self._s)

    def transition(self, body_step: BodyStep, commanded: BodyStep | None = None,
                   posture: BodyPose | None = None, footing: Footing | None = None) -> GaitTransition[S]:
        state = self._advance(self._s, body_step, commanded, posture, footing)
        return GaitTransition(self, self._s, state, self._output(state))

    def commit(self, transition: GaitTransition) -> GaitOutput:
        if transition.gait is not self or transition.before is not self._s:
            raise ValueError('transition was not computed from this gait\'s current state')
        self._s = transition.state
        self.cycle += 1
        self._committed(transition.state)
        return transition.output

    def step(self, body_step: BodyStep, commanded: BodyStep | None = None,
             footing: Footing | None = None) -> GaitOutput:
        return self.commit(self.transition(body_step, commanded, self.posture, footing))

    def preview(self, body_step: BodyStep, commanded: BodyStep | None = None,
                footing: Footing | None = None) -> GaitOutput:
        """The output ``step`` would give, without changing the gait."""
        return self.transition(body_step, commanded, self.posture, footing).output

    # ---- for the subclass ----
    def _advance(self, s: S, body_step: BodyStep, commanded: BodyStep | None,
                 posture: BodyPose | None, footing: Footing | None) -> S:
        raise NotImplementedError

    def _output(self, s: S) -> GaitOutput:
        raise NotImplementedError

    def _committed(self, s: S) -> None:
        """After a commit (``self._s`` is ``s`` and ``cycle`` counted)."""


def stability_margin(feet: np.ndarray, modes: np.ndarray, com=(0.0, 0.0)) -> float:
    """Static stability margin (4.2.2), m: distance from the centre of mass projection ``com``
    (x, y) to the nearest edge of the support polygon (convex hull of the stance feet, x-y);
    negative when the projection lies outside it (statically unstable). With fewer than three
    stance feet the "polygon" is a segment or a point, and the margin is minus the distance to it
    (``tigerbug.support``)."""
    xy = {(f[0], f[1]) for f, m in zip(np.asarray(feet, dtype=float).tolist(), np.asarray(modes).tolist())
          if m == STANCE}
    return float_points_margin(xy, com)
