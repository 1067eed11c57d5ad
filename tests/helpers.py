"""Helpers shared by the tests (fixtures are in conftest.py): the tiny dataset of the trainer's
tests, made by the real generator, and small functions on frames and folders.

``tiny_dataset`` renders 3 messages (ASCEND, DESCEND, BATTERY_LOW) in one pool condition with
``aqua_sim.dataset.generate_dataset``: 2 instances each, 64 x 64 px, the first second of each
gesture (30 frames), so 6 clips in a few seconds on 2 cores. The pool is the condition where
the robot is largest in frame, so a tiny network can fit these clips in a bounded number of
steps. The folder is made once per test session and shared (tests that damage a dataset work
on a copy, ``copy_dataset``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

TINY_GESTURES = ("ascend", "descend", "battery_low")
TINY_LABELS = ("ASCEND", "DESCEND", "BATTERY_LOW")
TINY_CONDITIONS = ("pool_training_tank",)
_CACHE_NAME = "rrcommnet_tiny_dataset"


def water_cast(frames: np.ndarray) -> np.ndarray:
    """The same scene in a dimmer, browner water: per-channel gain and offset, exact in uint8
    for pixels up to 83."""
    return (frames.astype(np.int32) * np.array([2, 1, 3]) + np.array([10, 40, 5])).astype(np.uint8)


def make_tiny_dataset(tmp_path_factory) -> Path:
    """The shared tiny dataset (rendered on first use in this session)."""
    from aqua_sim.dataset import generate_dataset

    root = tmp_path_factory.getbasetemp() / _CACHE_NAME
    if (root / "annotations" / "train.txt").is_file():
        return root
    report = generate_dataset(
        root,
        gestures=list(TINY_GESTURES),
        conditions=list(TINY_CONDITIONS),
        instances=2,
        size=(64, 64),
        workers=2,
        max_duration_s=1.0,
        progress=False,
    )
    assert report.ok, report.summary()
    return root


def copy_dataset(root: Path, dest: Path) -> Path:
    """A private copy of a dataset that a test may damage."""
    shutil.copytree(root, dest)
    return dest


def data_root_copy(dest: Path, gestures: dict[str, str] = (), waters: dict[str, str] = ()) -> Path:
    """A folder for ``$AQUA_SIM_ROOT``: copies of gestures/ and environments/ with extra files
    (name -> YAML text) written into them, and a link to assets/."""
    from aqua_sim import ASSETS_DIR, ENVIRONMENTS_DIR, GESTURES_DIR

    dest.mkdir(parents=True, exist_ok=True)
    shutil.copytree(GESTURES_DIR, dest / "gestures")
    shutil.copytree(ENVIRONMENTS_DIR, dest / "environments")
    (dest / "assets").symlink_to(ASSETS_DIR, target_is_directory=True)
    for folder, extra in (("gestures", gestures), ("environments", waters)):
        for name, text in dict(extra).items():
            (dest / folder / name).write_text(text)
    return dest
