"""The package.xml files stay valid format-3 manifests that `rosdep install` can resolve.

- every package.xml parses and validates with catkin_pkg (the parser colcon, rosdep and bloom use)
  as format 3, with no warning and no dependency declared twice;
- the dependencies that have no rosdep key, installed with pip by the README's install line, are
  pinned in requirements.txt (so that line installs each of them, at the pinned version).
"""
from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[2]
MANIFESTS = sorted(p.relative_to(ROOT) for p in ROOT.glob('*/package.xml')) + sorted(
    p.relative_to(ROOT) for p in ROOT.glob('vendor/*/package.xml'))
DEPEND_KINDS = ('buildtool_depends', 'build_depends', 'build_export_depends', 'exec_depends',
                'test_depends', 'doc_depends')


def test_every_package_has_a_manifest():
    assert {str(p.parent) for p in MANIFESTS} >= {
        'src', 'tigerbug_msgs', 'tigerbug_control', 'tigerbug_driver', 'tigerbug_teleop'}


@pytest.mark.parametrize('manifest', MANIFESTS, ids=str)
def test_manifest_is_valid_format_3(manifest):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        package = parse_package(str(ROOT / manifest), warnings=(found := []))
    assert package.package_format == 3
    assert found == [] and [str(w.message) for w in caught] == []
    for kind in DEPEND_KINDS:
        names = [d.name for d in getattr(package, kind)]
        assert len(names) == len(set(names)), f'{manifest}: a {kind} entry is declared twice'


def test_pip_only_dependencies_are_pinned():
    readme = (ROOT / 'README.md').read_text()
    line = re.search(r"pip install \$\(grep -E '\^\(([\w|-]+)\)==' src/tigerbug/requirements.txt\)",
                     readme)
    assert line, 'README: the pip line of "With a full ROS 2 Jazzy install" is gone'
    pinned = dict(re.findall(r'^([\w.-]+)==(\S+)$', (ROOT / 'requirements.txt').read_text(), re.M))
    names = line.group(1).split('|')
    assert 'nevergrad' in names and all(name in pinned for name in names), (
        names, sorted(set(names) - set(pinned)))
    # ... and none of them is declared as a (non-existent) rosdep key after all
    for manifest in MANIFESTS:
        declared = re.findall(r'<\w*depend>([^<]+)<', (ROOT / manifest).read_text())
        assert not [k for k in declared for n in names if k.startswith(f'python3-{n}')], manifest
