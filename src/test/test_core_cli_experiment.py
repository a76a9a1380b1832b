"""`tigerbug experiment`: the report of a tiny run (every experiment, the kinematic body) has its
files and the thesis' numbers beside ours; the chapter 5 helpers compute what they say."""
import json
import math

import pytest

from tigerbug.cli.experiment import main
from tigerbug.experiment import chapter5 as c5
from tigerbug.experiment import run_walk
from tigerbug.gait.base import BodyStep, GaitParams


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
    # 60 mm stance stroke at 5 mm (12 cycles) + a swing at the stance pace (12): a 24-cycle period;
    # legs in mid-air at the start first land (half a swing: 6 cycles); recognised the cycle the
    # 4th period ends (onset + 4 x 24 - 1, as the detector counts: 33 -> 128 from all stance)
    assert c5.least_recognition((1, 0, 1, 0, 1, 0), 'apex', p) == 95
    assert c5.least_recognition((1, 1, 0, 0, 0, 0), 'apex', p) == 6 + 95
    assert c5.least_recognition((1, 0, 1, 0, 0, 0), 'apex', p) == 6 + 95
    assert c5.least_recognition((1, 1, 0, 0, 0, 0), 'ground', p) == 95
    assert c5.least_recognition((1, 1, 0, 0, 0, 0), 'apex', p, per='step') == 6 + 47
    # with the fastest swing the bounds allow (8 cycles): a 20-cycle period
    assert c5.least_recognition((1, 1, 0, 0, 0, 0), 'apex', p, fastest=True) == 4 + 79
    r0 = run_walk('free', p, BodyStep(0.0, 0.005, 0.0), 200, physics='none')
    assert r0.recognised_cycle == r0.onset + 4 * 24 - 1
    # no rule of ours beats the bound
    r = run_walk('free', p, BodyStep(0.0, 0.005, 0.0), 200, physics='none', start=(1, 1, 0, 0, 0, 0),
                 start_reading='apex')
    assert r.recognised_cycle >= c5.least_recognition((1, 1, 0, 0, 0, 0), 'apex', p)


def test_turn_step_keeps_the_feet_within_the_cap_and_the_radius():
    s = c5.turn_step(0.3)
    assert s.dyaw == pytest.approx(s.dx / 0.3) and s.dy == 0.0
    r = run_walk('tripod', GaitParams(step_length=0.005), s, 120, physics='none')
    assert c5.walked_radius(r.traces['pose']) == pytest.approx(0.3, rel=0.02)
    assert c5.turn_step(math.inf).dyaw == 0.0
