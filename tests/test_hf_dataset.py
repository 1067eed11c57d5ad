"""The dataset card: a generated dataset loads with Hugging Face ``datasets`` with its labels.

A tiny dataset is made by the real generator (two messages that are not the first classes, one
training and one test water, 0.6 s clips at 64 x 48 px) and loaded with
``datasets.load_dataset(OUT)``, as a user would: ``label`` must be a ``ClassLabel`` with the 15
names of ``classInd.txt`` in order, each row's label id its record's ``label_id``, and a video
decoded by ``datasets`` (torchcodec) must be frame for frame what aqua-sim's own reader gives.
``datasets`` and torchcodec are the ``hf`` extra (``pip install -e ".[test,hf]"``, which
``make setup`` does); only that test is skipped where they are not importable.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from aqua_sim.dataset import card, generate_dataset, validate_dataset
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset.video import read_frames

pytestmark = pytest.mark.slow  # renders a dataset

GESTURES = ["ascend", "u_turn"]  # label ids 2 and 9: a subset that does not start at 0
CONDITIONS = ["pool_training_tank", "pool_outdoor_sunny"]  # one train, one test water


@pytest.fixture(scope="module")
def small_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("hf") / "data"
    report = generate_dataset(
        out,
        gestures=GESTURES,
        conditions=CONDITIONS,
        size=(64, 48),
        fps=15.0,
        max_duration_s=0.6,
        layers=("mask",),
        robot_colour="per-clip",  # both optional record fields, so the card must declare them
        workers=2,
        progress=False,
    )
    assert report.ok, report.summary()
    return out


def _records(root, split):
    lines = (root / split / fmt.METADATA).read_text(encoding="utf-8").splitlines()
    return [json.loads(line) for line in lines]


def test_generate_writes_the_card_and_validate_accepts_it(small_set):
    description = json.loads((small_set / fmt.DATASET_JSON).read_text(encoding="utf-8"))
    text = (small_set / fmt.DATASET_CARD).read_text(encoding="utf-8")
    assert text == card.dataset_card(description)
    names = list(fmt.read_class_index(small_set / fmt.CLASS_IND))
    assert card.card_class_names(text) == names and len(names) == 15
    declared = {f["name"] for f in card.features(description)}
    for split in fmt.SPLITS:
        for record in _records(small_set, split):
            assert set(record) - {"file_name"} <= declared, "a record field the card lacks"
    report = validate_dataset(small_set, decode=False)
    assert report.ok, report.problems
    assert not report.warnings


def test_validate_refuses_a_card_whose_labels_are_out_of_order(small_set, tmp_path):
    out = shutil.copytree(small_set, tmp_path / "copy")
    path = out / fmt.DATASET_CARD
    text = path.read_text(encoding="utf-8")
    path.write_text(text.replace("'0': BATTERY_LOW", "'0': YES", 1), encoding="utf-8")
    report = validate_dataset(out, decode=False)
    assert any(fmt.DATASET_CARD in p and fmt.CLASS_IND in p for p in report.problems)
    path.unlink()
    report = validate_dataset(out, decode=False)
    assert report.ok and any(fmt.DATASET_CARD in w for w in report.warnings)


def test_load_dataset_gives_class_labels_and_the_same_frames(small_set, tmp_path):
    datasets = pytest.importorskip("datasets")
    pytest.importorskip("torchcodec")
    loaded = datasets.load_dataset(str(small_set), cache_dir=str(tmp_path / "cache"))
    names = list(fmt.read_class_index(small_set / fmt.CLASS_IND))
    for split in fmt.SPLITS:
        ds = loaded[split]
        label = ds.features["label"]
        assert isinstance(label, datasets.ClassLabel) and label.names == names
        records = {r["clip_id"]: r for r in _records(small_set, split)}
        assert set(ds.column_names) == {"video"} | (
            set(next(iter(records.values()))) - {"file_name"}
        )
        rows = ds.select_columns(["clip_id", "label", "label_id"])
        assert sorted(rows["clip_id"]) == sorted(records)
        for row in rows:
            assert row["label"] == row["label_id"] == records[row["clip_id"]]["label_id"]
    row = loaded["test"][0]
    record = next(r for r in _records(small_set, "test") if r["clip_id"] == row["clip_id"])
    decoded = row["video"][:].data.numpy().transpose(0, 2, 3, 1)  # NCHW -> NHWC, RGB uint8
    ours = read_frames(small_set / "test" / record["file_name"])
    assert decoded.shape == ours.shape == (record["frames"], 48, 64, 3)
    np.testing.assert_array_equal(decoded, ours)


def test_opencv_decodes_the_same_frames(small_set):
    """docs/dataset.md names the decoders checked frame for frame on aqua-sim's clips."""
    import cv2

    record = _records(small_set, "train")[0]
    capture = cv2.VideoCapture(str(small_set / "train" / record["file_name"]))
    frames = []
    while True:
        ok, bgr = capture.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    capture.release()
    np.testing.assert_array_equal(
        np.stack(frames), read_frames(small_set / "train" / record["file_name"])
    )
