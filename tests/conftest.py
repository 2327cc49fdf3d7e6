"""Shared test fixtures: tiny runs on one Numba thread; the CUDA backend's tests on numba-cuda's simulator;
the Numba cache warmed before pytest-xdist's workers start; the long tests scheduled first."""

from __future__ import annotations

import os

# The CUDA backend's tests (tests/test_cuda_*.py) run on the CUDA simulator, which needs no GPU; it must be
# chosen before numba is first imported. FLOODSPH_TEST_GPU=1 runs them on a real device instead.
if os.environ.get("FLOODSPH_TEST_GPU") != "1":
    os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")

import numba  # noqa: E402
import pytest  # noqa: E402

#: short runs that compile the step's kernels, 2D and 3D, for :func:`pytest_sessionstart`: one list per
#: process, in order (the second run of each list finds the first one's kernels in the cache)
WARM_UP = (
    (["run", "dambreak-dry", "--dx", "0.025", "--t-end", "0.002"],  # 2D: mDBC, δ-SPH, the neighbour record
     ["run", "jet-tank", "--dx", "0.02", "--t-end", "0.002"]),  # 2D open boundaries: inlet, pressure outlets
    (["bench", "--dim", "3", "--particles", "3000", "--steps", "2"],  # 3D, DBC walls
     ["run", "manhole-street-3d", "--dx", "0.04", "--t-end", "0.002"]),  # 3D open boundaries, plates, shafts
)


def _warm_up(commands, folder):
    """Run the floodsph ``commands`` one after the other on one Numba thread, output under ``folder``;
    returns the first failure's message, or None."""
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    for k, args in enumerate(commands):
        if args[0] == "run":
            args = [*args, "--out", os.path.join(folder, str(k)), "--no-progress"]
        done = subprocess.run([sys.executable, "-m", "floodsph", *args], capture_output=True, text=True, env=env,
                              timeout=1800)
        if done.returncode != 0:
            return f"floodsph {' '.join(args)} exited {done.returncode}: {done.stderr[-500:]}"
    return None


def pytest_sessionstart(session):
    """Before pytest-xdist starts its workers, compile the step's kernels into Numba's on-disk cache, in
    parallel processes (:data:`WARM_UP`). On a clean clone every worker would otherwise compile the same
    kernels at the same time (the symmetric pair loop alone takes ~40 s in 2D); with the cache
    written, each takes them from it. With the cache warm this costs a few seconds. A warm-up that
    fails only prints why: the tests that need those kernels then fail on their own."""
    import tempfile
    from concurrent.futures import ThreadPoolExecutor

    workers = getattr(session.config.option, "numprocesses", None)
    if hasattr(session.config, "workerinput") or not isinstance(workers, int) or workers < 2:
        return
    with tempfile.TemporaryDirectory(prefix="floodsph-warm-up-") as folder:
        with ThreadPoolExecutor(len(WARM_UP)) as pool:
            failures = list(pool.map(_warm_up, WARM_UP, [os.path.join(folder, str(k)) for k in range(len(WARM_UP))]))
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    for failure in filter(None, failures):
        line = f"warm-up of the Numba cache: {failure}"
        if reporter is not None:
            reporter.write_line(line, yellow=True)
        else:
            print(line)


def pytest_collection_modifyitems(config, items):
    """The tests marked ``long`` (≳ 10 s each, pyproject.toml's markers) run first, the rest in file order:
    pytest-xdist's workers take the tests one at a time (``--maxschedchunk 1``), so the long ones are shared
    between them and the short ones fill the gaps at the end, instead of one worker finishing alone on a
    long test. The tests that start solver subprocesses (the sweeps' Dask workers) are not marked: run
    after the in-process tests, they find the Numba cache written, where first on a clean clone every
    subprocess would compile the kernels anew."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


@pytest.fixture(scope="session", autouse=True)
def one_numba_thread_per_test_worker():
    """Under pytest-xdist (``-n``, as in pyproject.toml's addopts) each worker process runs its tests on one
    Numba thread: the workers already fill the cores, and parallel loops whose threads outnumber the cores
    wait at every barrier for a descheduled one. Tests that need several threads set them themselves."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        numba.set_num_threads(1)
    yield


@pytest.fixture(scope="module")
def one_numba_thread():
    """Run a module's tiny cases on one Numba thread: at ~500 particles threads gain nothing, and on
    a loaded machine parallel loops that wait for a descheduled thread are several times slower.
    Restored afterwards. Use with ``pytestmark = pytest.mark.usefixtures("one_numba_thread")``."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)
