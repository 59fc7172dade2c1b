"""Markers of the suite and the rule for tests that need the real data (realdata.py)."""

import pytest

from realdata import require


def pytest_configure(config):
    config.addinivalue_line("markers", "realdata(*parts): needs DATA/parts; skipped when missing, failed in CI")
    config.addinivalue_line("markers", "slow: a long real-data end-to-end test; 'bash tests/run.sh --all' "
                                       "and .ci/run run it, the default 'bash tests/run.sh' does not")


def pytest_runtest_setup(item):
    for mark in item.iter_markers("realdata"):
        require(*mark.args)


@pytest.fixture(scope="session")
def data_dir():
    """The real data folder (skips the test when missing; fails it in CI)."""
    return require()
