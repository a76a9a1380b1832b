"""The calibration both tigerbug_driver nodes load: a user's file, else the one shipped in share/."""
from __future__ import annotations

from pathlib import Path

from tigerbug.ros.ament import ExecutableNotFound, share_directory
from tigerbug.ssc32.calibration import Calibration

PACKAGE = 'tigerbug_driver'


def shipped_calibration_path() -> Path | None:
    """share/tigerbug_driver/config/calibration.yaml (the thesis' Tables B1/B2, Eq. B1), if installed."""
    try:
        path = share_directory(PACKAGE) / 'config' / 'calibration.yaml'
    except ExecutableNotFound:
        return None
    return path if path.is_file() else None


def load_calibration(path: str, logger) -> Calibration:
    """``path`` if given (CalibrationError when broken), else the shipped file, else the built-in
    thesis values (with a warning)."""
    if path:
        return Calibration.load(path)
    shipped = shipped_calibration_path()
    if shipped is not None:
        return Calibration.load(shipped)
    logger.warn('shipped calibration.yaml not found; using the thesis values built in')
    return Calibration.default()
