"""Shared configuration of the physics tests: the hypothesis profile, a one-thread fixture, and a
measurement cache of the session's own (never the user's)."""

from __future__ import annotations

import os
import tempfile

import numba
import pytest
from hypothesis import HealthCheck, settings

# numba compiles on first call, so the first example of a property test can take seconds: no deadline.
# derandomize: the examples are drawn from a fixed seed, so the suite gives the same verdict on every run.
settings.register_profile("powdercloud", deadline=None, max_examples=25, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
settings.load_profile("powdercloud")

# the campaign's report caches its measurements (powdercloud.campaign.cache); the tests keep theirs apart
os.environ["POWDERCLOUD_CACHE"] = tempfile.mkdtemp(prefix="powdercloud-test-cache-")


@pytest.fixture
def single_thread():
    """Run the compiled kernels on one thread for the duration of a test.

    Used by the time-stepping tests: for the few hundred particles they integrate, one product is a
    fraction of a millisecond, and on a loaded 2-core machine a 2-thread parallel region can wait a
    whole scheduler slice (~10-20 ms, measured) for its second thread, which would make these tests
    slow without testing anything more.  The threaded path is tested in test_mobility.py.
    """
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)
