"""Experiments on the virtual TigerBug: the headless walk runner (``run_walk``) and the thesis'
chapter 5 experiments side by side with its numbers (``tigerbug experiment``)."""
from .runner import (DEFAULT_RATE_HZ, PHYSICS, START_READINGS, THESIS_RATE_HZ, Velocity, WalkResult,
                     make_body, run_walk, run_walks, start_state)

__all__ = ['DEFAULT_RATE_HZ', 'PHYSICS', 'START_READINGS', 'THESIS_RATE_HZ', 'Velocity', 'WalkResult',
           'make_body', 'run_walk', 'run_walks', 'start_state']
