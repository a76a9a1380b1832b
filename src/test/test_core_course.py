"""`tigerbug course` (issue 12's terrain course): a quick course on MuJoCo -- flat and a 20 mm step,
the blind tripod and the free gait, one seed, 0.8 m -- writes its report, and every number in it
comes from the walks: the blind gaits cross flat ground and fall on the step."""
import json

import pytest

from tigerbug.cli.course import main
from tigerbug.experiment import course as C
from tigerbug.experiment import run_walk
from tigerbug.gait.base import BodyStep


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp('course')
    assert main(str(out), workers=1, quick=True, progress=False) == 0
    return out, json.loads((out / 'results.json').read_text())


def test_quick_course_writes_report_json_and_gait_diagrams(quick):
    out, res = quick
    assert {'report.md', 'results.json', 'gait_flat.png', 'gait_step20.png'} <= {p.name for p in out.iterdir()}
    for png in out.glob('*.png'):
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert res['distance'] == 0.8 and res['seeds'] == 1
    assert {(w['terrain'], w['gait']) for w in res['walks']} == {
        ('flat', 'tripod'), ('flat', 'free'), ('step20', 'tripod'), ('step20', 'free')}
    md = (out / 'report.md').read_text()
    for text in ('| terrain | gait |', 'fixed tripod (blind)', 'free gait, no contact', 'load average',
                 '5.4.2', 'gait_step20.png', 'wall time'):
        assert text in md
    assert res['wall_time'] > 0 and res['cpu_time'] > 0


def test_blind_gaits_cross_flat_and_fall_on_the_step(quick):
    _, res = quick
    walks = {(w['terrain'], w['gait']): w for w in res['walks']}
    rows = {(r['terrain'], r['gait']): r for r in res['table']}
    for gait in ('tripod', 'free'):
        flat, step = walks['flat', gait], walks['step20', gait]
        # flat: crossed the finish line, and the walk ended there (not at the cycle budget)
        assert flat['crossed'] and flat['falls'] == 0 and flat['success']
        assert flat['x'] >= 0.8 and flat['cycles'] < C.STALL_FACTOR * 0.8 / flat['speed']
        assert rows['flat', gait]['success'] == 1.0 and rows['flat', gait]['falls'] == 0
        # the 20 mm step (0.5 m ahead) trips the blind gaits: a fall (the walk ends there) or a stall
        assert not step['success'] and (step['falls'] == 1 or step['stalled'])
        assert step['x'] < 0.8 and rows['step20', gait]['success'] == 0.0
        assert rows['step20', gait]['falls'] + rows['step20', gait]['stalls'] == 1
    # the table is computed from the walks
    for key, r in rows.items():
        if not r['run']:
            continue
        w = walks[key]
        assert r['per_cycle'] == pytest.approx(w['distance'] / w['cycles']) and r['mean_x'] == w['x']
        assert r['pattern'] == w['pattern'] and r['min_margin'] == w['min_margin']
        assert r['slip_per_m'] == pytest.approx(w['slip'] / w['distance'])
    assert walks['flat', 'tripod']['min_margin'] > 0 and walks['flat', 'free']['min_margin'] > 0
    assert walks['flat', 'tripod']['pattern'] == 'tripod'


def test_blind_free_gait_walks_the_modes_of_flat_ground(quick):
    _, res = quick
    conv = {c['terrain']: c for c in res['convergence']['free']}
    # open loop: until it fell on the step, its legs did exactly what they did on flat ground
    assert conv['step20']['same_modes_as_flat'] == 1
    flat = next(w for w in res['walks'] if w['terrain'] == 'flat' and w['gait'] == 'free')
    step = next(w for w in res['walks'] if w['terrain'] == 'step20' and w['gait'] == 'free')
    n = min(len(flat['modes']), len(step['modes']))
    assert n > 50 and flat['modes'][:n] == step['modes'][:n]


def test_walk_runner_stops_at_the_finish_line_or_the_first_fall():
    kw = dict(gait='tripod', command=BodyStep(0.006, 0.0, 0.0), cycles=400, physics='kinematic',
              hold_time=0.2, traces=True)
    r = run_walk(**kw, stop_distance=0.3)
    assert r.traces['pose'][-1, 0] >= 0.3 > r.traces['pose'][-2, 0]
    assert r.cycles == len(r.traces['modes']) < 400
    with pytest.raises(ValueError):
        run_walk(**kw, stop_distance=-1.0)


def test_walk_runner_levels_the_body_like_posture_controller():
    """``run_walk(level=True)``: the posture controller's levelling on the body's measured attitude
    (in the node graph posture_controller levels every gait). On a 10 deg slope the body stands
    parallel to the slope without it and levels with it; without it nothing levels the body (the
    free gait with contact walked rubble pitched up to 0.26 rad)."""
    import math
    kw = dict(gait='tripod', command=BodyStep(0.0, 0.0, 0.0), cycles=60, physics='kinematic', terrain='slope',
              body_options=dict(pitch=-math.radians(10.0)), hold_time=0.5)
    tilted = run_walk(**kw)
    level = run_walk(**kw, level=True)
    assert abs(tilted.traces['pose'][-1, 4]) > 0.17
    assert abs(level.traces['pose'][-1, 4]) < 0.005 and level.falls == 0


def test_walk_runner_can_feed_the_contacts_late():
    """``run_walk(contact_delay=k)``: the contacts reach the gait k cycles late (as over DDS); the
    lift rule waits for a touchdown's contact, so late contacts slow the walk."""
    kw = dict(gait='free', command=BodyStep(0.005, 0.0, 0.0), cycles=150, physics='kinematic', contacts=True,
              hold_time=0.2, traces=False)
    on_time, late = run_walk(**kw).distance, run_walk(**kw, contact_delay=3).distance
    assert late < 0.9 * on_time
    with pytest.raises(ValueError):
        run_walk(**kw, contact_delay=-1)


def test_bad_arguments_are_refused(tmp_path, capsys):
    assert main(str(tmp_path / 'x'), terrains='moon', progress=False) == 2
    assert 'moon' in capsys.readouterr().err
    assert main(str(tmp_path / 'x'), gaits='crawl', progress=False) == 2
    assert main(str(tmp_path / 'x'), seeds=0, progress=False) == 2
    assert not (tmp_path / 'x').exists()


def test_walking_on_past_falls_keeps_the_fall_rule_figures_and_counts_tip_overs(quick):
    # --walk-on: the walks go on past their falls to their first tip-over; the fall rule's
    # figures are those of the walk up to its first fall, the same as the quick course's
    _, res = quick
    on = C.run_course([C.terrain_by_name('step20')], [C.gait_by_name('tripod')], seeds=1,
                      distance=0.8, workers=1, walk_on=True)
    before = next(w for w in res['walks'] if w['terrain'] == 'step20' and w['gait'] == 'tripod')
    after = on['walks'][0]
    for key in ('cycles', 'x', 'falls', 'success', 'stalled', 'per_cycle', 'body_margin_p5', 'min_margin',
                'slip', 'pattern', 'support_sequence'):
        assert after[key] == pytest.approx(before[key]), key
    assert after['falls'] == 1 and after['cycles_walked'] > after['cycles'] and after['fall_events'] >= 1
    assert after['tipovers'] in (0, 1) and after['x_end'] > after['x']
    row = on['table'][0]
    assert row['tipovers'] == after['tipovers'] and row['mean_x_end'] == after['x_end']
