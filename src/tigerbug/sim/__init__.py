"""The virtual TigerBug's body, ROS-free: two backends behind one interface (``Body``).

    from tigerbug.sim import make_body
    body = make_body('mujoco', terrain='rubble', seed=3)      # or 'kinematic' (planar terrain only)
    state = body.step(angles18, dt=0.02)      # state.pose, .margin, .contacts, .forces, .falls, ...

``kinematic`` (``VirtualBody``): the body moved quasi-statically from the feet (massless legs,
rigid point feet, friction as a slip tolerance): the fast ideal robot. ``mujoco`` (``MujocoBody``,
imported on first use): rigid-body dynamics, servo torque and speed, friction, terrain.
Terrains: ``tigerbug.sim.terrain``; the IMU model: ``tigerbug.sim.imu``.
"""
from ..support import stability_margin, support_polygon
from .backend import PHYSICS, Body, make_body
from .body_motion import ROBOT_MASS, SimState, VirtualBody
from .ground import Ground
from .terrain import KINDS, Terrain, TerrainError, load_terrain

__all__ = [
           'KINDS',
           'PHYSICS',
           'ROBOT_MASS',
           'Body',
           'Ground',
           'SimState',
           'Terrain',
           'TerrainError',
           'VirtualBody',
           'load_terrain',
           'make_body',
           'stability_margin',
           'support_polygon',
]
