import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

import skicarve as sc  # noqa: E402


@pytest.fixture(scope="session")
def example_ski():
    return sc.builtin_ski("example")
