"""The virtual TigerBug's body motion, ROS-free: which feet touch the ground, where the body goes
when the feet in contact stay put, the support polygon, static stability and foot slip.

    from tigerbug.sim import VirtualBody, Ground
    body = VirtualBody(ground=Ground(slope_roll=0.0, slope_pitch=math.radians(10)))
    state = body.step(angles18, dt=0.02)      # state.pose, state.margin, state.contacts, ...
"""
from .body_motion import SimState, VirtualBody
from .ground import Ground
from .support import stability_margin, support_polygon

__all__ = ['Ground', 'SimState', 'VirtualBody', 'stability_margin', 'support_polygon']
