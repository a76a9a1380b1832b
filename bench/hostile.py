"""Falls under a hostile command stream, headless: the core Controller + IK driving a simulated body
(MuJoCo by default) with random cmd_vel, body_pose and set_gait for --seconds per seed.

    ./bootstrap.sh run python bench/hostile.py [--seeds 10] [--seconds 60] [--physics mujoco|kinematic]
                                               [--contacts both|on|off]

Every 0.5 s (on average) a new random command: velocity up to the maxima and beyond, a body pose
from neutral to far out of reach (the controller clamps it), and every ~5 s a gait switch. Prints
the falls per seed (SimState.falls: the support polygon's margin went negative with a leg lifted)
and the load average, since the machine may be shared.

--contacts on: the body's foot contacts (SimState.contacts, .forces) go to the controller every
cycle (``Controller.set_foot_contacts``), as virtual_tigerbug's `foot_contacts` do; off: blind
(the lift rule then bounds the servo lag from the commanded motion); both (default): each seed both
ways.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from tigerbug.body import BodyPose
from tigerbug.controller import Controller, ControllerConfig
from tigerbug.gait import gait_names
from tigerbug.sim import make_body

RATE = 50.0


def run(seed: int, seconds: float, physics: str, contacts: bool = True,
        config: ControllerConfig | None = None) -> tuple[int, float, float]:
    """Falls after the rise (s > 3) of one seed's hostile stream, the time simulated and the
    path the body walked meanwhile (m, in the ground plane: it did not just stand still)."""
    rng = np.random.default_rng(seed)
    ctl = Controller(config or ControllerConfig(stand_time=1.0, use_foot_contacts=contacts))
    body = make_body(physics, seed=seed)
    ctl.request_stand()
    gaits = [g for g in gait_names()]
    t = 0.0
    dt = 1.0 / RATE
    cmd = (0.0, 0.0, 0.0)
    falls0 = None
    path = 0.0
    last_xy = None
    for _ in range(int(seconds * RATE)):
        if t > 3.0:                                  # risen: the hostile part
            if rng.random() < dt / 0.5:
                cmd = (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-1.2, 1.2))
            if rng.random() < dt / 0.7:
                far = rng.random() < 0.3
                s = 10.0 if far else 1.0
                ctl.set_body_pose(BodyPose(*(rng.uniform(-0.03, 0.03, 3) * s), *(rng.uniform(-0.3, 0.3, 3) * s)))
            if rng.random() < dt / 5.0:
                ctl.set_gait(str(rng.choice(gaits)))
        ctl.set_cmd_vel(*cmd, t)
        out = ctl.tick(t)
        state = body.step(out.angles.reshape(18), dt)
        if contacts:
            ctl.set_foot_contacts(state.contacts, state.forces)
        if falls0 is None and t > 3.0:
            falls0 = state.falls
        if t > 3.0:
            xy = np.asarray(state.position[:2], dtype=float)
            if last_xy is not None:
                path += float(np.hypot(*(xy - last_xy)))
            last_xy = xy
        t += dt
    return int(state.falls - (falls0 or 0)), t, path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=int, default=10)
    ap.add_argument('--seconds', type=float, default=60.0)
    ap.add_argument('--physics', default='mujoco', choices=('mujoco', 'kinematic'))
    ap.add_argument('--contacts', default='both', choices=('both', 'on', 'off'))
    args = ap.parse_args(argv)
    modes = {'both': (True, False), 'on': (True,), 'off': (False,)}[args.contacts]
    for contacts in modes:
        total = 0
        walked = 0.0
        t0 = time.monotonic()
        how = 'foot contacts' if contacts else 'blind'
        for seed in range(args.seeds):
            falls, _, path = run(seed, args.seconds, args.physics, contacts)
            total += falls
            walked += path
            print(f'seed {seed}: {falls} falls in {args.seconds:g} s, walked {path:.1f} m ({args.physics}, {how})',
                  flush=True)
        print(f'total ({how}): {total} falls in {args.seeds} x {args.seconds:g} s, walked {walked:.1f} m; '
              f'wall {time.monotonic() - t0:.0f} s; load average {os.getloadavg()[0]:.1f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
