"""The URDF's kinematic chain (parsed as XML, composed with numpy) puts every foot where the
core's forward kinematics (Eq. A2) does; names and limits are docs/interface.md's / Table 1's; the
committed tigerbug_driver/urdf/tigerbug.urdf is what the generator makes."""
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from tigerbug.kinematics import foot_positions
from tigerbug.model import JOINT_NAMES, LEGS, TIGERBUG
from tigerbug.urdf import generate, main

COMMITTED = Path(__file__).resolve().parents[2] / 'tigerbug_driver' / 'urdf' / 'tigerbug.urdf'


def rpy_matrix(r, p, y):
    """URDF: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_rotation(axis, angle):
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def parse(text):
    root = ET.fromstring(text)
    joints = {}
    for j in root.findall('joint'):
        o = j.find('origin')
        xyz = [float(v) for v in o.get('xyz').split()]
        rpy = [float(v) for v in o.get('rpy').split()]
        t = np.eye(4)
        t[:3, :3] = rpy_matrix(*rpy)
        t[:3, 3] = xyz
        axis = j.find('axis')
        lim = j.find('limit')
        joints[j.get('name')] = dict(
            type=j.get('type'), parent=j.find('parent').get('link'), child=j.find('child').get('link'),
            origin=t, axis=None if axis is None else np.array([float(v) for v in axis.get('xyz').split()]),
            limit=None if lim is None else (float(lim.get('lower')), float(lim.get('upper'))))
    links = {ln.get('name') for ln in root.findall('link')}
    return root, joints, links


def urdf_feet(joints, q):
    """Walk each leg's chain from base_link to its foot link."""
    by_parent = {}
    for name, j in joints.items():
        by_parent.setdefault(j['parent'], []).append(name)
    feet = np.zeros((6, 3))
    for k in LEGS:
        t = np.eye(4)
        link = 'base_link'
        while link != f'leg{k}_foot':
            (name,) = [n for n in by_parent[link] if n.startswith(f'leg{k}_')]
            j = joints[name]
            t = t @ j['origin']
            if j['type'] == 'revolute':
                m = np.eye(4)
                m[:3, :3] = axis_rotation(j['axis'], q[JOINT_NAMES.index(name)])
                t = t @ m
            link = j['child']
        feet[k - 1] = t[:3, 3]
    return feet


def test_chain_reproduces_the_forward_kinematics():
    _, joints, _ = parse(generate())
    rng = np.random.default_rng(5)
    for q in [np.zeros(18)] + [rng.uniform(np.tile(TIGERBUG.lower_limits, 6), np.tile(TIGERBUG.upper_limits, 6))
                               for _ in range(200)]:
        np.testing.assert_allclose(urdf_feet(joints, q), foot_positions(q.reshape(6, 3)), atol=1e-12)


def test_standing_pose_at_servo_centres():
    _, joints, _ = parse(generate())
    feet = urdf_feet(joints, np.zeros(18))
    np.testing.assert_allclose(feet[:, 2], -0.106, atol=1e-12)
    np.testing.assert_allclose(np.hypot(feet[:, 0], feet[:, 1]), 0.239, atol=1e-12)


def test_names_limits_and_tree():
    root, joints, links = parse(generate())
    assert root.get('name') == 'tigerbug'
    revolute = sorted(n for n, j in joints.items() if j['type'] == 'revolute')
    assert revolute == sorted(JOINT_NAMES)
    for name in JOINT_NAMES:
        lim = TIGERBUG.joint_limits[('hip', 'knee', 'ankle').index(name.split('_')[1])]
        assert joints[name]['limit'] == (lim.lower, lim.upper)
    assert 'base_link' in links and all(f'leg{k}_foot' in links for k in LEGS)
    children = [j['child'] for j in joints.values()]
    assert len(children) == len(set(children)) == len(links) - 1       # a tree rooted at base_link
    assert 'base_link' not in children


def test_committed_urdf_is_the_generated_one():
    assert COMMITTED.read_text(encoding='utf-8') == generate(), \
        'regenerate with: python -m tigerbug.urdf -o tigerbug_driver/urdf/tigerbug.urdf'


def test_cli_writes_the_file(tmp_path, capsys):
    out = tmp_path / 'x.urdf'
    assert main(['-o', str(out)]) == 0
    assert out.read_text() == generate()
    assert main([]) == 0
    assert capsys.readouterr().out == generate()
