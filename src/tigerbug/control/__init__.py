"""The parts of the gait controller's cycle (``tigerbug.controller.Controller``), one job each:

    states   the state machine: resting, rising, standing, walking, homing, sitting, and the
             requests (stand, sit, home) waiting for the walk to stop
    limits   velocity ramps, the per-cycle step cap, the joint speed cap, the posture's rate limit
    search   the reachable-step search: the largest fraction of a cycle's change whose feet the
             legs reach within their limits, as a typed ``Attempt``
    homing   the homing plan (one tripod at a time back to the home stance), a dataclass
"""
from .homing import HomingPlan
from .limits import JointSpeedLimit, cap_step, follow_pose, ramp_velocity, recovery_rate
from .search import Attempt, largest_acceptable, search_walk
from .states import STATES, StateMachine

__all__ = ['STATES', 'Attempt', 'HomingPlan', 'JointSpeedLimit', 'StateMachine', 'cap_step', 'follow_pose',
           'largest_acceptable', 'ramp_velocity', 'recovery_rate', 'search_walk']
