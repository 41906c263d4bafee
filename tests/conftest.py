import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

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
