"""The code checks of the repository, run by the test command so that CI enforces them:

- ruff over the whole repository (rules in pyproject.toml, [tool.ruff]);
- mypy on the core library (tigerbug without tigerbug.ros and tigerbug.cli; [tool.mypy]);
- the import contracts of the layers with import-linter ([tool.importlinter]): the core imports no
  ROS, no tools and no test support; the ROS glue no tools; nothing installed the test support.

Each check skips, naming the tool, where the tool is not installed (e.g. a system ROS 2 without the
pip tools of requirements.txt).
"""
from __future__ import annotations

import ast
import importlib.util
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'pyproject.toml'
CORE = ROOT / 'src' / 'tigerbug'
#: subpackages of tigerbug outside the core library
NOT_CORE = {'ros', 'cli', 'tune'}
#: where import-linter finds the packages of this checkout (the sources, not an install)
IMPORT_PATH = [ROOT / 'src', ROOT / 'src' / 'test_support', ROOT / 'tigerbug_control', ROOT / 'tigerbug_driver',
               ROOT / 'tigerbug_teleop']


def need(module: str, pip_name: str) -> None:
    if importlib.util.find_spec(module) is None:
        pytest.skip(f'{pip_name} is not installed (pip install -r requirements.txt)')


def run(cmd: list[str], cwd: Path = ROOT, env: dict | None = None, timeout: float = 120.0):
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def lint_imports(cwd: Path, path: list[Path]):
    exe = shutil.which('lint-imports', path=str(Path(sys.executable).parent)) or shutil.which('lint-imports')
    if exe is None:
        pytest.skip('import-linter is installed but its lint-imports command is not on PATH')
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(str(p) for p in path))
    return run([exe, '--config', str(CONFIG), '--no-cache'], cwd=cwd, env=env)


def test_ruff_finds_nothing():
    need('ruff', 'ruff')
    out = run([sys.executable, '-m', 'ruff', 'check', '--no-cache', '--config', str(CONFIG), str(ROOT)])
    assert out.returncode == 0, f'ruff check:\n{out.stdout}{out.stderr}'


def test_mypy_passes_on_the_core_library(tmp_path):
    need('mypy', 'mypy')
    # the cache lives in the build tree (a clean clone gets one after its first run)
    cache = ROOT / 'build' / 'mypy_cache' if (ROOT / 'build').is_dir() else tmp_path / 'mypy_cache'
    out = run([sys.executable, '-m', 'mypy', '--config-file', str(CONFIG), '--cache-dir', str(cache)])
    assert out.returncode == 0, f'mypy:\n{out.stdout}{out.stderr}'


def contracts() -> dict[str, dict]:
    with open(CONFIG, 'rb') as f:
        return {c['id']: c for c in tomllib.load(f)['tool']['importlinter']['contracts']}


def test_the_pure_core_contract_names_every_core_module():
    """A new module of the core must be listed in the contract (else nothing checks it)."""
    core = {f'tigerbug.{p.stem if p.suffix else p.name}' for p in CORE.iterdir()
            if (p.suffix == '.py' and p.stem != '__init__') or (p / '__init__.py').is_file()}
    core -= {f'tigerbug.{n}' for n in NOT_CORE}
    listed = set(contracts()['pure-core']['source_modules'])
    assert core - listed == set(), 'add these core modules to [tool.importlinter] pure-core in pyproject.toml'
    assert listed - core == set(), 'these modules of the pure-core contract no longer exist'
    init = ast.parse((CORE / '__init__.py').read_text())
    assert not any(isinstance(n, (ast.Import, ast.ImportFrom)) for n in ast.walk(init)), \
        'tigerbug/__init__.py is outside the contract (it is every layer\'s parent): it imports nothing'


def test_the_import_contracts_are_kept():
    need('importlinter', 'import-linter')
    out = lint_imports(ROOT, IMPORT_PATH)
    assert out.returncode == 0, f'lint-imports:\n{out.stdout}{out.stderr}'
    assert 'broken' in out.stdout and ' 0 broken' in out.stdout, out.stdout


def test_the_pure_core_contract_catches_a_core_module_importing_rclpy(tmp_path):
    """The contract is not vacuous: a copy of the core where one module imports rclpy breaks it."""
    need('importlinter', 'import-linter')
    shutil.copytree(CORE, tmp_path / 'tigerbug', ignore=shutil.ignore_patterns('__pycache__'))
    model = tmp_path / 'tigerbug' / 'model.py'
    model.write_text(model.read_text() + '\n\ndef _spin():\n    import rclpy\n    return rclpy\n')
    out = lint_imports(tmp_path, [tmp_path, *IMPORT_PATH[1:]])
    assert out.returncode != 0, out.stdout
    assert 'tigerbug.model is not allowed to import rclpy' in out.stdout, out.stdout
