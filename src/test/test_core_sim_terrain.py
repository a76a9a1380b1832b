"""Terrain descriptions (tigerbug.sim.terrain) and the body factory's contract (tigerbug.sim.make_body):
presets with size parameters, YAML files, clear refusals naming the parameter, and which backend
supports which terrain."""
import math

import numpy as np
import pytest

from tigerbug.model import STANDING_ANGLES
from tigerbug.sim import (
    KINDS,
    Body,
    Terrain,
    TerrainError,
    VirtualBody,
    load_terrain,
    make_body,
)
from tigerbug.sim.contact import static_normal_forces


def test_presets_and_their_surfaces():
    assert set(KINDS) == {'flat', 'slope', 'steps', 'rubble', 'gap', 'ramp'}
    flat = load_terrain('flat')
    assert flat.planar and np.all(flat.elevation(np.linspace(-1, 3, 9), 0.0) == 0.0)
    assert load_terrain('slope').pitch == pytest.approx(math.radians(10))
    steps = load_terrain('steps', height=0.04, start=0.5, run=0.3, count=2)
    z = steps.elevation(np.array([0.4, 0.6, 0.9, 1.2, 1.5, 1.9]), 0.0)
    assert z.tolist() == pytest.approx([0.0, 0.04, 0.08, 0.04, 0.0, 0.0])
    gap = load_terrain('gap', width=0.06, start=0.5)
    assert gap.elevation(0.52, 0.3) == pytest.approx(-gap.depth) and gap.elevation(0.57, 0) == 0.0
    ramp = load_terrain('ramp', angle=math.radians(10), height=0.05, start=0.5, run=0.2)
    top_from = 0.5 + 0.05 / math.tan(math.radians(10))
    assert ramp.elevation(0.5 + 0.1, 0) == pytest.approx(0.1 * math.tan(math.radians(10)))
    assert ramp.elevation(top_from + 0.1, 0) == pytest.approx(0.05)
    assert ramp.elevation(top_from + 0.2 + 1.0, 0) == 0.0
    # outside the extent of a non-planar terrain there is no ground
    assert steps.elevation(10.0, 0.0) < -0.1


def test_rubble_is_seeded_with_the_rms_and_feature_size_asked_for():
    a = load_terrain('rubble', rms=0.02, feature=0.05, seed=4)
    b = load_terrain('rubble', rms=0.02, feature=0.05, seed=4)
    c = load_terrain('rubble', rms=0.02, feature=0.05, seed=5)
    ha, hc = a.heightmap(), c.heightmap()
    assert np.array_equal(ha, b.heightmap()) and not np.array_equal(ha, hc)
    xs, ys = a.grid()
    far = np.hypot(xs[None, :], ys[:, None]) > a.clear + a.feature
    assert ha[far].std() == pytest.approx(0.02, rel=0.1)
    assert np.all(ha[np.hypot(xs[None, :], ys[:, None]) < a.clear] == 0.0)     # flat start
    # the feature size is the correlation length: neighbours one cell apart nearly equal,
    # points 5 features apart uncorrelated
    row = ha[len(ys) // 4]
    def lag(n):
        return np.corrcoef(row[:-n], row[n:])[0, 1]
    assert lag(1) > 0.9 and abs(lag(int(5 * a.feature / a.resolution))) < 0.3
    with pytest.raises(TerrainError, match='seed'):
        load_terrain('rubble').heightmap()
    assert load_terrain('rubble').with_seed(3).seed == 3 and a.with_seed(9).seed == 4


def test_yaml_files_and_errors_that_name_the_parameter(tmp_path):
    f = tmp_path / 'course.yaml'
    f.write_text('kind: steps\nheight: 0.04\ncount: 2\n')
    t = load_terrain(str(f))
    assert (t.kind, t.height, t.count) == ('steps', 0.04, 2)
    assert load_terrain(str(f), height=0.02).height == 0.02          # parameters override the file
    assert load_terrain({'kind': 'gap', 'width': 0.1}).width == 0.1
    cases = {'kind: lava\n': 'kind', 'kind: steps\nheigth: 0.1\n': 'heigth',
             'kind: steps\nheight: -1\n': 'height', 'kind: steps\ncount: 1.5\n': 'count',
             'height: 0.1\n': 'kind', '[1, 2]\n': 'mapping', 'kind: steps\nheight: [\n': 'YAML',
             'kind: rubble\nrms: .nan\n': 'rms', 'kind: gap\nwidth: "wide"\n': 'width'}
    for text, word in cases.items():
        f.write_text(text)
        with pytest.raises(TerrainError, match=word):
            load_terrain(str(f))
    with pytest.raises(TerrainError, match='cannot read'):
        load_terrain(str(tmp_path / 'missing.yaml'))
    with pytest.raises(TerrainError, match='neither a preset'):
        load_terrain('moon')
    with pytest.raises(TerrainError, match='resolution'):
        load_terrain('rubble', resolution=0.002, x_max=100.0)


def test_both_backends_are_bodies_and_the_kinematic_one_refuses_what_it_cannot_model():
    k = make_body('kinematic', terrain='slope', pitch=math.radians(5))
    assert isinstance(k, Body) and isinstance(k, VirtualBody) and k.physics == 'kinematic'
    assert k.terrain == Terrain('slope', pitch=math.radians(5))
    assert k.ground.slope_pitch == pytest.approx(math.radians(5))
    for kind in ('steps', 'rubble', 'gap', 'ramp'):
        with pytest.raises(TerrainError, match='kinematic body supports only a plane'):
            make_body('kinematic', terrain=kind)
    with pytest.raises(ValueError, match='physics'):
        make_body('bullet')
    with pytest.raises(TypeError, match='frobnicate'):
        make_body('kinematic', frobnicate=1)
    with pytest.raises(TypeError, match='frobnicate'):
        make_body('mujoco', frobnicate=1)
    with pytest.raises(ValueError, match='seed'):
        make_body('kinematic', seed=-1)
    m = make_body('mujoco', terrain='rubble', seed=7)
    assert isinstance(m, Body) and m.physics == 'mujoco' and m.terrain.seed == 7


def test_the_kinematic_body_reports_the_static_load_on_each_foot():
    body = make_body('kinematic')
    s = body.step(STANDING_ANGLES, 0.02)
    weight = body.mass * 9.80665
    assert s.forces.sum() == pytest.approx(weight) and np.allclose(s.forces, weight / 6)
    q = STANDING_ANGLES.copy()
    q[1::2, 1] = 0.3                                   # legs 2, 4, 6 lifted: a tripod carries it
    s = body.step(q, 0.02)
    assert s.contacts.tolist() == [True, False] * 3
    assert np.allclose(s.forces[::2], weight / 3) and np.all(s.forces[1::2] == 0.0)
    assert np.array_equal(s.joint_angles, q.reshape(-1)) and np.all(s.stall == 0.0)
    assert s.specific_force == pytest.approx([0.0, 0.0, 9.80665])
    # equilibrium: the load follows the centre of mass, never negative
    f = static_normal_forces(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]), (0.2, 0.2), 10.0)
    assert f.sum() == pytest.approx(10.0) and np.all(f >= 0)
    assert (f[:, None] * np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])).sum(0) / 10 == pytest.approx([0.2, 0.2])
