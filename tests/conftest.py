"""Shared fixtures, and the ``slow`` marker (``make test-fast`` runs ``-m "not slow"``).

A test is ``slow`` when it renders or trains: every test in the modules that do (marked with
``pytestmark``) and every test that uses the shared tiny dataset.
"""

from __future__ import annotations

import pytest
from helpers import make_tiny_dataset


def pytest_collection_modifyitems(config, items):
    for item in items:
        if "dataset_root" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)


@pytest.fixture
def one_torch_thread():
    """Tests run torch on one thread: on a 2-core machine shared with other work, two threads
    make the small networks of these tests up to 70x slower (see BENCHMARKS.md)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def dataset_root(tmp_path_factory):
    """The tiny dataset of the trainer's tests (``helpers.make_tiny_dataset``), made once per
    session; a test that damages it works on ``helpers.copy_dataset``."""
    return make_tiny_dataset(tmp_path_factory)
