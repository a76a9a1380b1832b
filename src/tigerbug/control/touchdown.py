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
from typing import Sequence

import numpy as np

from ..gait.base import STANCE, Footing
from ..model import LEG_COUNT

#: rad: a model servo this close to its command has arrived
_ARRIVED = 1e-4
#: s after the blind bound at which a commanded touchdown without any contact counts as complete
NO_CONTACT_WAIT = 0.25


class Touchdown:
    """Tracks each leg's touchdown from the commanded motion and the foot contacts."""

    def __init__(self, rate_hz: float, max_joint_speed: float, margin: float, contact_timeout: float):
        if not (rate_hz > 0 and max_joint_speed > 0 and margin >= 0 and contact_timeout > 0):
            raise ValueError('rate_hz, max_joint_speed and contact_timeout must be > 0, margin >= 0')
        self.rate_hz = float(rate_hz)
        self.max_joint_speed = float(max_joint_speed)
        self.margin = float(margin)
        self.contact_timeout = float(contact_timeout)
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

    # ---- inputs ----
    def set_contacts(self, contact: Sequence[bool], force: Sequence[float] | None = None) -> None:
        """The latest foot contacts (6 bools, leg 1 first) and normal forces (6 N, optional);
        applied at the next ``footing``, which stamps them with its time (ValueError if malformed)."""
        c = np.asarray(list(contact), dtype=bool)
        if c.shape != (LEG_COUNT,):
            raise ValueError(f'foot contacts need {LEG_COUNT} values, got {c.size}')
        f = None
        if force is not None:
            f = np.asarray(list(force), dtype=float)
            if f.shape != (LEG_COUNT,) or not np.all(np.isfinite(f)):
                raise ValueError(f'foot forces need {LEG_COUNT} finite values')
        self._contact, self._force = c, f
        self._contact_new = True

    def observe(self, angles: np.ndarray, modes: np.ndarray) -> None:
        """The angles (6, 3) and modes (6,) commanded this cycle."""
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
        self._stance = stance

    def transfer_from(self, other: 'Touchdown') -> None:
        """Carry the legs' state and the contacts over from ``other`` (a new configuration)."""
        self._servo = None if other._servo is None else other._servo.copy()
        self._stance, self._rest, self._touched = list(other._stance), list(other._rest), list(other._touched)
        self._contact, self._force = other._contact, other._force
        self._contact_time, self._contact_new = other._contact_time, other._contact_new

    # ---- output ----
    def contacts_fresh(self, now: float) -> bool:
        return self._contact is not None and now - self._contact_time <= self.contact_timeout

    def footing(self, now: float, use_contacts: bool = True) -> Footing:
        """Which legs' touchdown is complete at the start of the cycle at ``now`` (s)."""
        if self._contact_new:
            self._contact_time = now
            self._contact_new = False
        stance, rest = self._stance, self._rest
        if use_contacts and self.contacts_fresh(now):
            assert self._contact is not None
            self._touched = touched = [t or (st and c) for t, st, c in zip(self._touched, stance, self._contact.tolist())]
            waited = self.margin + NO_CONTACT_WAIT - 1e-9
            return Footing(np.array([st and (t or r >= waited) for st, t, r in zip(stance, touched, rest)]),
                           self._contact.copy(), None if self._force is None else self._force.copy())
        settled = self.margin - 1e-9
        down = [st and r >= settled for st, r in zip(stance, rest)]
        last = self._blind
        if last is None or last[0] != down:         # else the last cycle's (the legs' state held)
            a = np.array(down)
            a.flags.writeable = False
            last = self._blind = (down, Footing(a))
        return last[1]


__all__ = ['Touchdown']
