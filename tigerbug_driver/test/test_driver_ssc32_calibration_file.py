"""The shipped calibration.yaml is the thesis' Appendix B (Tables B1/B2, Eq. B1, direction +1, offset 0)
and is installed where ssc32_driver looks for it by default."""
from pathlib import Path

from tigerbug.ros.ament import share_directory
from tigerbug.ssc32.calibration import Calibration

SOURCE = Path(__file__).resolve().parents[1] / 'config' / 'calibration.yaml'


def test_source_file_is_the_thesis_calibration():
    cal = Calibration.load(SOURCE)
    assert cal == Calibration.default()
    assert cal.pwm_per_rad == 286.48
    assert all(cal.joint(n).direction == 1 and cal.joint(n).offset_us == 0 for n in cal.names)


def test_installed_in_share_and_identical():
    installed = share_directory('tigerbug_driver') / 'config' / 'calibration.yaml'
    assert installed.is_file()
    assert installed.read_text() == SOURCE.read_text()
