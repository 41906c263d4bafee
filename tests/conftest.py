import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
# backend="auto" compiles the kernels in this process, as "numba" does, instead of
# building them in the background and running the numpy code until they are ready: the
# tests that ask for "auto" (and skip without kernels) test the compiled kernels even on
# a cold cache (a fresh clone in CI). tests/test_background_build.py tests the background
# build in subprocesses of its own.
os.environ["SKICARVE_BACKGROUND_COMPILE"] = "0"

import skicarve as sc  # noqa: E402


@pytest.fixture(scope="session")
def example_ski():
    return sc.builtin_ski("example")


@pytest.fixture(params=["numba", "numpy"])
def backend(request):
    """The backend argument for a test that runs on the compiled kernels
    (skicarve.solvers._kernels) and on the numpy code they stand in for."""
    from skicarve.solvers.backend import kernels

    if request.param == "numba" and kernels("auto") is None:
        pytest.skip("numba is not installed (or SKICARVE_NUMBA=0)")
    return request.param
