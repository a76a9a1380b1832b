"""Issue 18 point 4: no fall of the MuJoCo TigerBug under a hostile command stream (random cmd_vel,
body_pose beyond reach, gait switches every ~5 s), with foot contacts and blind (the servo lag
bound). The stream is bench/hostile.py's (which runs 10 seeds x 60 s); here the seeds that fell
before the lift rule (seed 4 at 26 s, seed 5 at 39 s; 3 falls in 10 x 60 s), shortened."""
import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location('hostile', Path(__file__).resolve().parents[2] / 'bench' / 'hostile.py')
hostile = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(hostile)


@pytest.mark.parametrize('seed,seconds,contacts', [(4, 30.0, True), (4, 30.0, False), (5, 42.0, True)],
                         ids=['seed4-contacts', 'seed4-blind', 'seed5-contacts'])
def test_no_fall_under_the_hostile_stream(seed, seconds, contacts):
    falls, t, walked = hostile.run(seed, seconds, 'mujoco', contacts)
    assert t == pytest.approx(seconds, abs=0.05)
    assert falls == 0
    assert walked > 0.05 * (seconds - 3.0)          # it walked (not only stood): > 5 cm/s
