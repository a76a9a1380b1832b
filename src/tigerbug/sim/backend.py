"""The body backends of the virtual TigerBug behind one interface, and the factory that builds them.

    body = make_body('mujoco', terrain='rubble', seed=3, friction=0.8)
    body = make_body('kinematic', terrain='slope', pitch=math.radians(10))
    state = body.step(angles18, dt=0.02)        # a SimState

``physics``:
  ``kinematic``  ``VirtualBody``: the fast ideal robot (massless legs, rigid point feet, friction as
                 a slip tolerance, servos that reach every command at once); planar terrain only
                 (``flat``, ``slope``); other terrains raise ``TerrainError``.
  ``mujoco``     ``MujocoBody`` (tigerbug.sim.mujoco_body): rigid-body dynamics in MuJoCo,
                 position servos with the RS-1270's torque and speed, foot friction and contact
                 forces, every terrain kind.

``make_body`` splits its keyword arguments: the terrain's parameters (``tigerbug.sim.terrain``:
roll, pitch, height, width, rms, ...) override the terrain spec's; the rest are the backend's
options (``MujocoBody``/``VirtualBody`` keyword arguments). An unknown name is a TypeError naming it.
"""
from __future__ import annotations

from dataclasses import fields
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .body_motion import SimState, VirtualBody
from .contact import ContactTolerances
from .terrain import Terrain, TerrainError, load_terrain

#: The body backends ``make_body`` builds.
PHYSICS = ('mujoco', 'kinematic')

_TERRAIN_PARAMS = {f.name for f in fields(Terrain)} - {'kind'}


@runtime_checkable
class Body(Protocol):
    """What every body backend does (the gait runners, the optimiser and virtual_tigerbug rely on
    this and nothing else).

    ``step(angles, dt)``: hold the servos at ``angles`` for ``dt`` seconds of simulated time and
    return the new ``SimState``. ``angles``: (18,) in ``JOINT_NAMES`` order or (6, 3), servo angles
    in rad (0 = servo centre); NaN = that channel is relaxed (no pulse: the SSC-32's P0), the
    joint is limp. ``dt`` > 0; a physics backend integrates it in its own fixed time steps.

    ``reset(x, y, yaw)``: the body lying on its belly, legs limp, at terrain-plane coordinates
    (x, y) with heading ``yaw``; the time, falls and slip restart at 0. Until a step gives a pose it
    stays lying; the first pose raises it (kinematic: at once; mujoco: as fast as the servos can).

    ``state``: the last ``SimState`` (after ``reset``: the lying body).
    ``physics``: 'kinematic' or 'mujoco'. ``terrain``: the ``Terrain`` it stands on.

    ``snapshot()``: an opaque copy of the body's whole state; ``restore(snapshot)`` returns this
    body to it, after which the same angles give the same trajectory bit for bit (the walk runner
    reuses a body and the state after a rise it has simulated before). A snapshot of another body
    is refused.
    """
    physics: str

    @property
    def terrain(self) -> Terrain: ...

    @property
    def state(self) -> SimState: ...

    def step(self, angles, dt: float) -> SimState: ...

    def reset(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> None: ...

    def snapshot(self) -> object: ...

    def restore(self, snapshot: Any) -> None: ...


def make_body(physics: str = 'mujoco', terrain: str | Terrain | dict = 'flat', seed: int = 0,
              **options) -> Body:
    """Build a body backend (see the module docstring). ``seed`` fills in a random terrain's seed
    when the terrain gives none (``terrain=None`` is flat), and seeds the backend's noise (the MuJoCo body's is none: the
    physics is deterministic; sensor noise belongs to ``tigerbug.sim.imu``)."""
    if physics not in PHYSICS:
        raise ValueError(f'physics: {physics!r} is not a body backend (one of {", ".join(PHYSICS)})')
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f'seed: must be a non-negative integer, got {seed!r}')
    tparams = {k: options.pop(k) for k in list(options) if k in _TERRAIN_PARAMS}
    ter = load_terrain('flat' if terrain is None else terrain, **tparams).with_seed(int(seed))
    if physics == 'kinematic':
        if not ter.planar:
            raise TerrainError(f'terrain: the kinematic body supports only a plane (flat, slope), '
                               f'not {ter.kind!r}: use physics=mujoco')
        contact_tolerance = options.pop('contact_tolerance', None)
        if contact_tolerance is not None:
            options['tolerances'] = ContactTolerances.scaled(float(contact_tolerance))
        try:
            return VirtualBody(terrain=ter, **options)
        except TypeError as exc:
            raise TypeError(f'make_body(physics=kinematic): {exc}') from None
    from .mujoco_body import MujocoBody
    return MujocoBody(terrain=ter, seed=int(seed), **options)
