"""Find ROS 2 executables the way `ros2 run` does, without ros2cli or ament_index_python.

`ros2 run PKG EXE` looks PKG up in the ament index of every prefix on AMENT_PREFIX_PATH
(``<prefix>/share/ament_index/resource_index/packages/PKG``) and runs ``<prefix>/lib/PKG/EXE``.
"""
from __future__ import annotations

import os
from pathlib import Path


class ExecutableNotFound(LookupError):
    pass


def package_prefix(package: str, ament_prefix_path: str | None = None) -> Path:
    """The install prefix that holds ``package`` (first match on AMENT_PREFIX_PATH)."""
    paths = ament_prefix_path if ament_prefix_path is not None else os.environ.get('AMENT_PREFIX_PATH', '')
    for prefix in filter(None, paths.split(os.pathsep)):
        if (Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).is_file():
            return Path(prefix)
    raise ExecutableNotFound(
        f"package '{package}' not found on AMENT_PREFIX_PATH (did you source install/setup.bash?)")


def find_executable(package: str, executable: str, ament_prefix_path: str | None = None) -> Path:
    """``<prefix>/lib/<package>/<executable>``, as `ros2 run` resolves it."""
    prefix = package_prefix(package, ament_prefix_path)
    path = prefix / 'lib' / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        available = sorted(p.name for p in (prefix / 'lib' / package).glob('*')
                           if p.is_file() and os.access(p, os.X_OK))
        raise ExecutableNotFound(
            f"no executable '{executable}' in package '{package}' (found: {', '.join(available) or 'none'})")
    return path


def share_directory(package: str, ament_prefix_path: str | None = None) -> Path:
    """``<prefix>/share/<package>``, like ament_index_python.get_package_share_directory."""
    return package_prefix(package, ament_prefix_path) / 'share' / package
