"""When is a commanded touchdown a foot on the ground? The gait controller's answer (``Footing``,
``tigerbug.gait.base``) for the lift rule: a leg may lift only while both its neighbours'
touchdown is complete (issue 18 point 4).

A gait ends a swing by commanding the foot onto the ground; the servos lag their command, so the
foot is still descending for a while. Lifting a neighbour in the next cycle (as the gaits did)
leaves the body on one foot fewer than the gait believes. Two sources, the first one available:

* foot contact (``set_contacts``: `foot_contacts` of virtual_tigerbug, a foot switch or force
  sensor; leg 1 first). A leg's touchdown is complete once its foot has reported contact since it
  was commanded down (a stance foot the others unload below the contact threshold later stays
  down: on six feet the load share is indeterminate and often near zero on one). A stance foot
  that reports no contact at all is taken as down ``NO_CONTACT_WAIT`` s after the blind bound
  (the fixed gaits are blind to terrain; the free gait puts no foot in stance without ground).
  Contacts older than ``contact_timeout`` s are stale: the controller is blind again (no
  publisher: blind from the start).
* stamps (``set_contacts(..., stamp=)`` and ``observe(..., stamp=)``, one clock): a reading
  arrives cycles after the physics state it describes (over DDS: the command's way to the
  servos and the contact's way back). It is attributed to the newest cycle whose command the
  state can already reflect, its stamp at least that cycle's plus ``latency`` s (the command's
  way to the servos and their move); ``Footing.lag`` says how many commands were issued after
  that one. A leg's touchdown is complete only on a reading of a cycle in which it was already
  commanded down (a contact measured before it, of the stance it lifted from or of the swing,
  is not its touchdown). A reading older than the one held, one that describes a state older
  than ``max_age`` s before the last command, or one before every cycle kept, is ignored
  (missing readings: the last one held, then blind). Without stamps a reading is taken as of
  the last command (lag 0).
* blind: the servo lag bounded from the commanded motion. A model servo per joint follows the
  commanded angles at the joint speed cap (``max_joint_speed``, RS-1270 2.2.2); a leg's touchdown
  is complete once it is commanded in stance, its model servos have reached the commanded angles
  (the time the servo needs at the cap to cover what was commanded) and ``margin`` s more have
  passed (the servo's own settling, which the cap does not bound: under load it is slower).

``observe`` takes every cycle's commanded angles and modes; ``footing`` is called at the start of
a cycle.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Sequence

import numpy as np

from ..gait.base import STANCE, Footing
from ..model import LEG_COUNT

#: rad: a model servo this close to its command has arrived
_ARRIVED = 1e-4
#: s after the blind bound at which a commanded touchdown without any contact counts as complete
NO_CONTACT_WAIT = 0.25
#: cycles whose command stamps are kept for the attribution of stamped readings
HISTORY = 64


class Touchdown:
    """Tracks each leg's touchdown from the commanded motion and the foot contacts."""

    def __init__(self, rate_hz: float, max_joint_speed: float, margin: float, contact_timeout: float,
                 latency: float = 0.0, max_age: float = math.inf):
        if not (rate_hz > 0 and max_joint_speed > 0 and margin >= 0 and contact_timeout > 0
                and latency >= 0 and max_age > 0):
            raise ValueError('rate_hz, max_joint_speed, contact_timeout and max_age must be > 0, margin and '
                             'latency >= 0')
        self.rate_hz = float(rate_hz)
        self.max_joint_speed = float(max_joint_speed)
        self.margin = float(margin)
        self.contact_timeout = float(contact_timeout)
        self.latency = float(latency)
        self.max_age = float(max_age)
        # the legs' state; per leg, plain floats and bools (six values: no numpy call's overhead)
        self._servo: np.ndarray | None = None         # (6, 3) model servo angles
        self._stance = [True] * LEG_COUNT               # commanded in stance in the last cycle observed
        self._rest = [math.inf] * LEG_COUNT             # s each stance leg has been at rest (observe)
        self._contact: np.ndarray | None = None
        self._force: np.ndarray | None = None
        self._contact_time = -math.inf
        self._contact_new = False
        self._touched = [False] * LEG_COUNT             # contact seen since the commanded touchdown
        self._blind: tuple[list[bool], Footing] | None = None   # the last blind footing (down, Footing)
        # stamped readings: the cycles observed (their number and command stamps) and each leg's
        # first stance cycle; the reading held, its stamp and the cycle it is attributed to
        self._cycle = -1                                # the last cycle observed (0 the first)
        self._sent: deque[tuple[int, float]] = deque(maxlen=HISTORY)    # (cycle, command stamp)
        self._down_since = [-1] * LEG_COUNT             # cycle each stance leg was commanded down
        self._pending: tuple = (None, None, None)      # the reading not yet applied (contact, force, stamp)
        self._stamp = -math.inf                         # the stamp of the reading held
        self._of_cycle: int | None = None               # its cycle (None: of the last command)

    # ---- inputs ----
    def set_contacts(self, contact: Sequence[bool], force: Sequence[float] | None = None,
                     stamp: float | None = None) -> None:
        """The latest foot contacts (6 bools, leg 1 first) and normal forces (6 N, optional);
        applied at the next ``footing``, which takes their arrival time as its own (ValueError if
        malformed). ``stamp`` (s, the clock of ``observe``'s stamps): the time of the physics state
        they describe; a reading stamped before the one held is ignored."""
        c = np.asarray(list(contact), dtype=bool)
        if c.shape != (LEG_COUNT,):
            raise ValueError(f'foot contacts need {LEG_COUNT} values, got {c.size}')
        f = None
        if force is not None:
            f = np.asarray(list(force), dtype=float)
            if f.shape != (LEG_COUNT,) or not np.all(np.isfinite(f)):
                raise ValueError(f'foot forces need {LEG_COUNT} finite values')
        if stamp is not None:
            stamp = float(stamp)
            if not math.isfinite(stamp):
                raise ValueError(f'foot contacts stamp must be finite, got {stamp!r}')
            if stamp <= self._stamp:        # older than (or the same as) the reading held
                return
        self._pending = (c, f, stamp)
        self._contact_new = True

    def observe(self, angles: np.ndarray, modes: np.ndarray, stamp: float | None = None) -> None:
        """The angles (6, 3) and modes (6,) commanded this cycle; ``stamp`` (s): when they were
        issued (the stamp of their joint targets), for stamped readings."""
        q = np.asarray(angles, dtype=float).reshape(LEG_COUNT, 3)
        modes = np.asarray(modes).reshape(LEG_COUNT)
        dt = 1.0 / self.rate_hz
        if self._servo is None:
            self._servo = q.copy()
        else:                   # each model servo at most max_joint_speed * dt towards its command
            step = self.max_joint_speed * dt
            self._servo = self._servo + np.minimum(np.maximum(q - self._servo, -step), step)
        arrived = [a and b and c for a, b, c in (np.abs(q - self._servo) <= _ARRIVED).tolist()]   # .all(axis=1)
        stance = [m == STANCE for m in modes.tolist()]
        # s each leg has been at rest in stance (-1: not at rest), counted from the cycle its model
        # servos arrived in stance (0)
        self._rest = [(r + dt if r >= 0.0 else 0.0) if st and ok else -1.0
                      for r, st, ok in zip(self._rest, stance, arrived)]
        self._touched = [t and st for t, st in zip(self._touched, stance)]
        self._cycle = n = self._cycle + 1
        self._down_since = [d if (st and was) else n for d, st, was in zip(self._down_since, stance, self._stance)]
        self._stance = stance
        if stamp is not None:
            self._sent.append((n, float(stamp)))

    def transfer_from(self, other: 'Touchdown') -> None:
        """Carry the legs' state and the contacts over from ``other`` (a new configuration)."""
        self._servo = None if other._servo is None else other._servo.copy()
        self._stance, self._rest, self._touched = list(other._stance), list(other._rest), list(other._touched)
        self._contact, self._force, self._pending = other._contact, other._force, other._pending
        self._contact_time, self._contact_new = other._contact_time, other._contact_new
        self._cycle, self._sent, self._down_since = other._cycle, deque(other._sent, maxlen=HISTORY), list(other._down_since)
        self._stamp, self._of_cycle = other._stamp, other._of_cycle

    # ---- output ----
    def contacts_fresh(self, now: float) -> bool:
        """A reading is held, it arrived within ``contact_timeout`` s and (stamped) the state it
        describes is not older than ``max_age`` s before the last command."""
        if self._contact is None or now - self._contact_time > self.contact_timeout:
            return False
        return self._of_cycle is None or not self._sent or self._sent[-1][1] - self._stamp <= self.max_age

    def _attribute(self, stamp: float | None) -> bool:
        """Attribute a new reading stamped ``stamp`` to its cycle (``_of_cycle``: the newest
        cycle whose command stamp + ``latency`` <= ``stamp``; None: of the last command, an
        unstamped reading or no stamped commands). False if it is to be ignored: it describes a
        state older than ``max_age`` s before the last command, or one before every cycle kept."""
        sent = self._sent
        if stamp is None or not sent or sent[-1][0] != self._cycle:
            self._of_cycle = None
            return True
        if sent[-1][1] - stamp > self.max_age:
            return False
        reflects = stamp - self.latency + 1e-9
        for n, t in reversed(sent):
            if t <= reflects:
                self._of_cycle = n
                self._stamp = stamp
                return True
        return False

    @property
    def lag(self) -> int:
        """Commands issued after the one the reading held reflects (0: the last one's)."""
        return 0 if self._of_cycle is None else self._cycle - self._of_cycle

    def footing(self, now: float, use_contacts: bool = True) -> Footing:
        """Which legs' touchdown is complete at the start of the cycle at ``now`` (s)."""
        if self._contact_new:
            self._contact_new = False
            contact, force, stamp = self._pending
            if self._attribute(stamp):
                self._contact, self._force = contact, force
                self._contact_time = now
        stance, rest = self._stance, self._rest
        if use_contacts and self.contacts_fresh(now):
            contact, force = self._contact, self._force
            assert contact is not None
            of = self._cycle if self._of_cycle is None else self._of_cycle
            # a contact counts for a leg's touchdown only if measured once it was commanded down
            self._touched = touched = [t or (st and c and of >= d) for t, st, c, d in
                                       zip(self._touched, stance, contact.tolist(), self._down_since)]
            waited = self.margin + NO_CONTACT_WAIT - 1e-9
            return Footing(np.array([st and (t or r >= waited) for st, t, r in zip(stance, touched, rest)]),
                           contact.copy(), None if force is None else force.copy(), self.lag)
        settled = self.margin - 1e-9
        down = [st and r >= settled for st, r in zip(stance, rest)]
        last = self._blind
        if last is None or last[0] != down:         # else the last cycle's (the legs' state held)
            a = np.array(down)
            a.flags.writeable = False
            last = self._blind = (down, Footing(a))
        return last[1]


__all__ = ['Touchdown']
