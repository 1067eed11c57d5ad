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


@pytest.fixture(scope="session")
def tiny_checkpoint(dataset_root, tmp_path_factory):
    """best.pt of rrcommnet-tiny trained 2 epochs on the tiny dataset (once per session)."""
    import torch

    from aqua_sim.rrcommnet.train import TrainOptions, train

    out = tmp_path_factory.mktemp("tiny_run")
    before = torch.get_num_threads()
    torch.set_num_threads(1)  # as one_torch_thread, which a session fixture cannot use
    train(
        TrainOptions(
            data=str(dataset_root),
            out=str(out),
            model="rrcommnet-tiny",
            epochs=2,
            batch_size=3,
            val="none",
            workers=0,
            progress=False,
        )
    )
    torch.set_num_threads(before)
    return out / "best.pt"
