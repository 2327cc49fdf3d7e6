"""Shared test fixtures: tiny runs on one Numba thread; the CUDA backend's tests on numba-cuda's simulator."""

from __future__ import annotations

import os

# The CUDA backend's tests (tests/test_cuda_*.py) run on the CUDA simulator, which needs no GPU; it must be
# chosen before numba is first imported. FLOODSPH_TEST_GPU=1 runs them on a real device instead.
if os.environ.get("FLOODSPH_TEST_GPU") != "1":
    os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")

import numba  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture(scope="module")
def one_numba_thread():
    """Run a module's tiny cases on one Numba thread: at ~500 particles threads gain nothing, and on
    a loaded machine parallel loops that wait for a descheduled thread are several times slower.
    Restored afterwards. Use with ``pytestmark = pytest.mark.usefixtures("one_numba_thread")``."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)
