"""`tigerbug experiment`: the report of a tiny run (every experiment, the kinematic body) has its
files and the thesis' numbers beside ours; the chapter 5 helpers compute what they say."""
import json
import math

import numpy as np
import pytest

from tigerbug.cli.experiment import main
from tigerbug.experiment import chapter5 as c5
from tigerbug.experiment import run_walk
from tigerbug.gait.base import BodyStep, GaitParams
from tigerbug.gait.free_rules import FreeRules
from tigerbug.workspace import home_feet


def test_experiment_all_quick_writes_report_json_and_figures(tmp_path, capsys):
    out = tmp_path / 'exp'
    assert main('all', str(out), 'kinematic', quick=True, progress=False) == 0
    names = {p.name for p in out.iterdir()}
    assert {'report.md', 'results.json', 'table3.png', 'table4.png', 'walks_posture.png',
            'walks_turns.png', 'priority.png'} <= names
    for png in out.glob('*.png'):
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    res = json.loads((out / 'results.json').read_text())
    t3 = res['table3']['runs']['kinematic/default']
    assert t3['rows'][0]['thesis_cm'] == 25.4 and t3['rows'][0]['distance_cm'] > 0
    assert set(res['table3']['runs']) == {'kinematic/default', 'kinematic/thesis'}
    assert {'default/ground', 'default/apex', 'thesis/ground', 'thesis/apex'} <= set(res['table4']['runs'])
    assert all(x['same_sequence'] for x in res['table4']['body_check'])
    assert set(res['timing']) == {'table3', 'table4', 'walks', 'priority'}
    md = (out / 'report.md').read_text()
    for text in ('Table 3', 'Table 4', '367', 'Spearman', 'whole period', 'Figures 16-20', '6.3.4',
                 'Load average'):
        assert text in md
    assert main('table9', str(out), 'kinematic', quick=True, progress=False) == 2
    assert main('table3', str(out), 'bullet', quick=True, progress=False) == 2


def test_spearman_trend_and_least_recognition():
    assert c5.spearman([1, 2, 3], [10, 20, 30]) == pytest.approx(1.0)
    assert c5.spearman([1, 2, 3], [30, 20, 10]) == pytest.approx(-1.0)
    rows = [dict(max_r=0.6, step_mm=5, swing_mm=60, distance_cm=1.0),
            dict(max_r=0.6, step_mm=5, swing_mm=80, distance_cm=2.0),
            dict(max_r=0.6, step_mm=6, swing_mm=60, distance_cm=3.0)]
    assert c5.within_block_trend(rows)['every_block']
    th = [dict(max_r=mr, step_mm=st, swing_mm=sw, distance_cm=c) for (mr, st, sw), c in c5.THESIS_TABLE3]
    assert c5.within_block_trend(th)['every_block']          # 5.3.2: "increased in every case"
    p = GaitParams(step_length=0.005)
    # 60 mm stroke at 5 mm (12 cycles) + a swing at the stance pace (12): a 24-cycle period; a first
    # unit opened by half swings: 6 + 12; legs in mid-air of both tripods land first (cycle 5)
    assert c5.least_recognition((1, 0, 1, 0, 1, 0), 'apex', p) == 18 + 3 * 24
    assert c5.least_recognition((1, 0, 1, 0, 1, 0), 'apex', p, first_swing='whole') == 18 + 3 * 24
    assert c5.least_recognition((1, 0, 1, 0, 0, 0), 'apex', p) == 18 + 3 * 24
    assert c5.least_recognition((1, 0, 1, 0, 0, 0), 'apex', p, first_swing='whole') == 4 * 24
    assert c5.least_recognition((1, 1, 0, 0, 0, 0), 'apex', p) == 5 + 18 + 3 * 24
    assert c5.least_recognition((1, 1, 0, 0, 0, 0), 'apex', p, first_swing='whole') == 5 + 4 * 24 == 101
    assert c5.least_recognition((1, 1, 0, 0, 0, 0), 'ground', p) == c5.least_recognition((0,) * 6, 'apex', p) == 90
    assert c5.least_recognition((1, 1, 0, 0, 0, 0), 'apex', p, per='step') == 5 + 18 + 24
    # with the fastest swing the bounds allow (8 cycles): a 20-cycle period, a 16-cycle first unit
    assert c5.least_recognition((1, 1, 0, 0, 0, 0), 'apex', p, fastest=True) == 3 + 16 + 3 * 20
    with pytest.raises(ValueError):
        c5.least_recognition((0,) * 6, 'apex', p, first_swing='none')
    # the default rules (start_in_step) reach the bound; the restrictedness rules alone (whole
    # swings) never beat theirs
    alone = GaitParams(step_length=0.005, free_rules=FreeRules(start_in_step=False, follow_landing=False))
    for start in ((0,) * 6, (1, 1, 0, 0, 0, 0), (1, 0, 1, 0, 0, 0)):
        r = run_walk('free', p, BodyStep(0.0, 0.005, 0.0), 200, physics='none', start=start,
                     start_reading='apex')
        assert r.recognised_cycle == c5.least_recognition(start, 'apex', p)
        r = run_walk('free', alone, BodyStep(0.0, 0.005, 0.0), 200, physics='none', start=start,
                     start_reading='apex')
        assert r.recognised_cycle >= c5.least_recognition(start, 'apex', alone, first_swing='whole')


def test_turn_step_keeps_the_feet_within_the_cap_and_the_radius():
    s = c5.turn_step(0.3)
    assert s.dyaw == pytest.approx(s.dx / 0.3) and s.dy == 0.0
    r = run_walk('tripod', GaitParams(step_length=0.005), s, 120, physics='none')
    assert c5.walked_radius(r.traces['pose']) == pytest.approx(0.3, rel=0.02)
    assert c5.turn_step(math.inf).dyaw == 0.0
    # every home foot travels the cap, no more (the thesis' tight circles too: scaling a 1 m step
    # down was not linear in its rotation and turned the body ~4x too fast on a 57 mm circle)
    home = home_feet()
    for radius in (0.0, c5.THESIS_TURNS['Figure 20'], 0.3):
        s = c5.turn_step(radius)
        moved = s.ground_motion(home) - home
        assert 0.00499 <= np.hypot(moved[:, 0], moved[:, 1]).max() <= 0.005 + 1e-12, radius
    # the free gait walks the thesis' tightest circle on the kinematic robot
    r = run_walk('free', GaitParams(step_length=0.005), c5.turn_step(c5.THESIS_TURNS['Figure 20']), 200)
    assert c5.walked_radius(r.traces['pose']) == pytest.approx(c5.THESIS_TURNS['Figure 20'], rel=0.02)
    assert r.falls == 0 and r.dragged < 10
