import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

import skicarve as sc  # noqa: E402


@pytest.fixture(scope="session")
def example_ski():
    return sc.builtin_ski("example")


@pytest.fixture(params=["compiled", "numpy"])
def both_paths(request, monkeypatch):
    """Run a test with the compiled kernels (skicarve._kernels) and with the numpy code
    they stand in for; modules opt in with ``pytestmark = pytest.mark.usefixtures(...)``."""
    from skicarve import _kernels

    if request.param == "numpy":
        monkeypatch.setattr(_kernels, "ENABLED", False)
    elif _kernels.kernels() is None:
        pytest.skip("numba is not installed")
    return request.param
