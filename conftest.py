"""The test suite's root conftest, for every package's tests: machine-wide test slots
(tigerbug_testing.slots), and SIGINT deliverable to the processes the tests start."""
import signal

pytest_plugins = ['tigerbug_testing.slots']


def pytest_configure(config) -> None:
    # A shell that starts the suite in the background (`.ci/run &`) hands it SIGINT ignored, and
    # every process it starts inherits that: the tests of Ctrl-C would then test nothing.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
