"""`tigerbug tune`: gait-parameter optimisation on the virtual TigerBug (thesis 6.3.2).

The thesis proposes a particle swarm over the free gait's parameters with the robot's effective
forward displacement as the fitness. A study asks a nevergrad optimiser (PSO by default; CMA-ES,
DE or any nevergrad optimizer selectable) for a swarm of candidate gait_controller parameter sets
per iteration, walks each on the virtual robot (``tigerbug.experiment.run_walk``: N algorithm
cycles, MuJoCo or kinematic body, fixed seeds, one or more terrains averaged), scores it (forward
displacement, or speed, or static stability margin; falls and static instability as constraints)
and tells the losses back. A random search of the same budget runs beside it as the baseline.

    tigerbug.tune.space      the searched gait_controller parameters, bounds, reference sets
    tigerbug.tune.evaluate   one walk (what a worker runs) and the score of a candidate
    tigerbug.tune.backend    local process pool (every core) or Dask distributed (--scheduler)
    tigerbug.tune.journal    the saved state: study.json and one journal line per finished walk
    tigerbug.tune.study      the ask/tell loop, resume by replay, the held-out comparison
    tigerbug.tune.report     best_params.yaml (ROS parameter file), report.md/.json, convergence.png
    tigerbug.tune.cli        `tigerbug tune` (argparse only: importing it is cheap)
"""
