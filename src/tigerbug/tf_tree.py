"""The URDF's kinematic tree as transforms, the way robot_state_publisher sees it (ROS-free).

    tree = KinematicTree.from_urdf(text)
    tree.fixed_transforms()                        # [Transform] of the fixed joints (-> /tf_static)
    tree.moving_transforms({'leg1_hip': 0.3, ...}) # [Transform] of the others at those positions (-> /tf)
    tree.pose_in(frame, root='base_link')          # (R 3x3, t 3) of a frame in root, joints at 0

Each joint gives its child link's pose in its parent link: ``origin`` (xyz, rpy) then the motion
about/along ``axis`` (revolute and continuous: a rotation by the position; prismatic: a
translation). Only what robot_state_publisher publishes: no mimic joints, no floating/planar ones
(they are reported as unsupported and left out).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from .body import quaternion_from_rpy, rotation_rpy, rpy_from_rotation

MOVING = ('revolute', 'continuous', 'prismatic')


@dataclass(frozen=True)
class Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def transform(self, position: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(R, t) of the child link in the parent link at ``position`` (rad or m)."""
        r = rotation_rpy(*self.rpy)
        t = np.array(self.xyz, dtype=float)
        if self.type in ('revolute', 'continuous') and position:
            r = r @ axis_angle(np.array(self.axis), position)
        elif self.type == 'prismatic' and position:
            t = t + r @ (np.array(self.axis) * position)
        return r, t


@dataclass(frozen=True)
class Transform:
    """One edge of the tree: ``child`` in ``parent``, translation (m) and quaternion (x, y, z, w)."""
    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit ``axis`` by ``angle`` (Rodrigues)."""
    n = float(np.linalg.norm(axis))
    if n == 0.0:
        return np.eye(3)
    x, y, z = axis / n
    c, s = math.cos(angle), math.sin(angle)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def _floats(text: str | None, default: tuple[float, float, float]) -> tuple[float, float, float]:
    if text is None:
        return default
    vals = tuple(float(v) for v in text.split())
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f'expected three finite numbers, got {text!r}')
    return vals[0], vals[1], vals[2]


def _edge(j: Joint, r: np.ndarray, t: np.ndarray) -> Transform:
    return Transform(j.parent, j.child, (float(t[0]), float(t[1]), float(t[2])),
                     quaternion_from_rpy(*rpy_from_rotation(r)))


class KinematicTree:
    """See the module docstring."""

    def __init__(self, name: str, links: list[str], joints: list[Joint], unsupported: list[str]):
        self.name = name
        self.links = links
        self.joints = joints
        self.unsupported = unsupported                   # joint names left out (floating, planar...)
        self._by_child = {j.child: j for j in joints}

    @classmethod
    def from_urdf(cls, text: str) -> 'KinematicTree':
        """Parse URDF XML; ValueError with the reason if it is not a usable URDF."""
        try:
            root = ET.fromstring(text)
        except ET.ParseError as exc:
            raise ValueError(f'robot_description is not XML: {exc}') from None
        if root.tag != 'robot':
            raise ValueError(f'robot_description root element is <{root.tag}>, not <robot>')
        links = [ln.get('name', '') for ln in root.findall('link')]
        joints, unsupported = [], []
        for el in root.findall('joint'):
            name, kind = el.get('name', ''), el.get('type', '')
            parent, child = el.find('parent'), el.find('child')
            if parent is None or child is None:
                raise ValueError(f'joint {name!r} lacks <parent> or <child>')
            if kind not in MOVING and kind != 'fixed':
                unsupported.append(name)
                continue
            origin = el.find('origin')
            axis = el.find('axis')
            try:
                joints.append(Joint(
                    name, kind, parent.get('link', ''), child.get('link', ''),
                    _floats(origin.get('xyz') if origin is not None else None, (0.0, 0.0, 0.0)),
                    _floats(origin.get('rpy') if origin is not None else None, (0.0, 0.0, 0.0)),
                    _floats(axis.get('xyz') if axis is not None else None, (1.0, 0.0, 0.0))))
            except ValueError as exc:
                raise ValueError(f'joint {name!r}: {exc}') from None
        return cls(root.get('name', ''), links, joints, unsupported)

    @property
    def moving_joints(self) -> list[str]:
        return [j.name for j in self.joints if j.type in MOVING]

    def fixed_transforms(self) -> list[Transform]:
        return [_edge(j, *j.transform()) for j in self.joints if j.type == 'fixed']

    def moving_transforms(self, positions: dict[str, float]) -> list[Transform]:
        """The moving joints named in ``positions`` (finite values only) at those positions."""
        out = []
        for j in self.joints:
            if j.type in MOVING and j.name in positions:
                q = positions[j.name]
                if math.isfinite(q):
                    out.append(_edge(j, *j.transform(q)))
        return out

    def pose_in(self, frame: str, root: str = 'base_link',
                positions: dict[str, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(R, t) of ``frame`` in ``root`` along the tree (joints at ``positions``, else 0).
        KeyError if ``frame`` is not below ``root``."""
        r, t = np.eye(3), np.zeros(3)
        link = frame
        while link != root:
            j = self._by_child.get(link)
            if j is None:
                raise KeyError(f'frame {frame!r} is not below {root!r} in the URDF')
            jr, jt = j.transform((positions or {}).get(j.name, 0.0))
            r, t = jr @ r, jr @ t + jt
            link = j.parent
        return r, t


__all__ = ['Joint', 'KinematicTree', 'Transform', 'axis_angle']
