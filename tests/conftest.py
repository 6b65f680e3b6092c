"""Shared fixtures and options for the test suite.

``--validate`` runs the long validation cases, ``--stress`` the stiff and
extreme ones; both are skipped by default.
"""

import numpy as np
import pytest

from openmm_hshake.platforms import available_platforms


def pytest_addoption(parser):
    parser.addoption("--validate", action="store_true", default=False,
                     help="run long validation cases (marker 'validate')")
    parser.addoption("--stress", action="store_true", default=False,
                     help="run stiff and extreme cases (marker 'stress')")


def pytest_collection_modifyitems(config, items):
    for marker in ("validate", "stress"):
        if config.getoption(f"--{marker}"):
            continue
        skip = pytest.mark.skip(reason=f"needs --{marker}")
        for item in items:
            if marker in item.keywords:
                item.add_marker(skip)


@pytest.fixture(params=available_platforms())
def platform(request):
    """Name of each kernel platform that loads here."""
    return request.param


@pytest.fixture
def rng():
    """A seeded random generator: tests are reproducible."""
    return np.random.default_rng(20040101)
