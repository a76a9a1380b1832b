"""The test suite's root conftest: machine-wide test slots (tigerbug_testing.slots) for every package's tests."""
pytest_plugins = ['tigerbug_testing.slots']
