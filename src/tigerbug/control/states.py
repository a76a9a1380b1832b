"""The gait controller's state machine (``GaitState.state``)::

    resting --stand--> rising --(stand_time)--> standing <--> walking
       ^                                            |  \\--home--> homing --> standing
       \\------------- sitting <--(stand_time)-- sit (after the walk stopped and the legs homed)

The requests that wait for the walk to stop ('home', 'sit') are kept here in the order made; the
controller's cycle moves between the states.
"""
from __future__ import annotations

STATES = ('resting', 'rising', 'standing', 'walking', 'sitting', 'homing')


class StateMachine:
    """The state and the pending requests."""

    def __init__(self, state: str = 'resting'):
        self.state = state
        self.pending: list[str] = []            # 'home', 'sit': once the walk has stopped

    def wants(self, request: str) -> bool:
        return request in self.pending

    def drop(self, request: str) -> None:
        self.pending = [p for p in self.pending if p != request]

    def request_stand(self) -> str:
        if self.state in ('resting', 'sitting'):
            self.state = 'rising'
            self.drop('sit')
            return 'rising'
        if self.wants('sit'):
            self.drop('sit')
            return 'sit cancelled, standing'
        return f'already {self.state}'

    def request_sit(self) -> str:
        if self.state == 'resting':
            return 'already resting'
        if self.state == 'rising':
            self.state = 'sitting'
            return 'sitting'
        if self.state == 'sitting':
            return 'already sitting'
        if not self.wants('sit'):
            self.pending.append('sit')
        return 'stopping, homing the legs, then sitting'

    def request_home(self) -> tuple[bool, str]:
        if self.state in ('resting', 'rising', 'sitting'):
            return False, f'cannot home while {self.state}: stand first'
        if self.state == 'homing' or self.wants('home'):
            return True, 'already homing'
        self.pending.append('home')
        return True, 'stopping, then stepping the legs home'


__all__ = ['STATES', 'StateMachine']
