"""The parts of the gait controller's cycle (``tigerbug.controller.Controller``), one job each:

    states   the state machine: resting, rising, standing, walking, homing, sitting, and the
             requests (stand, sit, home) waiting for the walk to stop
    limits   velocity ramps, the per-cycle step cap, the joint speed cap, the posture's rate limit
    search   the reachable-step search: the largest fraction of a cycle's change whose feet the
             legs reach within their limits, as a typed ``Attempt``
    homing   the homing plan (one tripod at a time back to the home stance), a dataclass
    touchdown  when a commanded touchdown is a foot on the ground (foot contact, else the servo
             lag bound): the ``Footing`` of the lift rule
"""
from .homing import HomingPlan
from .limits import JointSpeedLimit, cap_step, follow_pose, ramp_velocity, recovery_rate
from .search import Attempt, largest_acceptable, search_walk
from .states import STATES, StateMachine
from .touchdown import Touchdown

__all__ = ['STATES', 'Attempt', 'HomingPlan', 'JointSpeedLimit', 'StateMachine', 'cap_step', 'follow_pose',
           'Touchdown', 'largest_acceptable', 'ramp_velocity', 'recovery_rate', 'search_walk']
