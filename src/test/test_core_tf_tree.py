"""The URDF's tree as transforms (tigerbug.tf_tree, what state_publisher publishes): chaining the
joints' transforms from base_link to each foot reproduces Eq. A2 (tigerbug.kinematics) at random
joint angles; malformed URDFs are refused with a reason."""
import numpy as np
import pytest

from tigerbug.body import rotation_rpy, rpy_from_quaternion
from tigerbug.kinematics import foot_positions
from tigerbug.model import JOINT_NAMES
from tigerbug.tf_tree import KinematicTree
from tigerbug.urdf import generate


def chain(edges, child):
    """Compose Transform edges (parent -> child) from base_link down to ``child``."""
    by_child = {e.child: e for e in edges}
    r, t = np.eye(3), np.zeros(3)
    while child != 'base_link':
        e = by_child[child]
        er = rotation_rpy(*rpy_from_quaternion(*e.rotation))
        r, t = er @ r, er @ t + np.array(e.translation)
        child = e.parent
    return r, t


def test_feet_from_the_tree_are_equation_a2():
    tree = KinematicTree.from_urdf(generate())
    assert sorted(tree.moving_joints) == sorted(JOINT_NAMES)
    assert {e.child for e in tree.fixed_transforms()} == {f'leg{k}_foot' for k in range(1, 7)}
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(-0.7, 0.7, (6, 3))
        edges = tree.fixed_transforms() + tree.moving_transforms(dict(zip(JOINT_NAMES, q.ravel())))
        feet = np.array([chain(edges, f'leg{k}_foot')[1] for k in range(1, 7)])
        np.testing.assert_allclose(feet, foot_positions(q), atol=1e-9)
        _, t = tree.pose_in('leg3_foot', positions=dict(zip(JOINT_NAMES, q.ravel())))
        np.testing.assert_allclose(t, foot_positions(q)[2], atol=1e-9)


@pytest.mark.parametrize('text, reason', [
    ('<robot', 'not XML'), ('<model/>', 'not <robot>'),
    ('<robot><joint name="j" type="fixed"><parent link="a"/></joint></robot>', 'lacks'),
    ('<robot><joint name="j" type="fixed"><parent link="a"/><child link="b"/>'
     '<origin xyz="0 nan 0"/></joint></robot>', 'finite')])
def test_malformed_urdf_refused(text, reason):
    with pytest.raises(ValueError, match=reason):
        KinematicTree.from_urdf(text)
