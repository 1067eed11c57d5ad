"""The bundled recognizer (models/rrcommnet-cpu/): it loads with weights_only, and ``predict``
uses it when no --checkpoint is given, naming the right message on clips rendered here; and
``export --compact``, which made it, keeps a run's scores."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from helpers import data_root_copy

from aqua_sim.cli import main
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset import generate_dataset
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import evaluate as reval
from aqua_sim.rrcommnet.checkpoint import BUNDLED_CHECKPOINT, COMPACT_KEYS
from aqua_sim.rrcommnet.train import load_checkpoint, model_from_checkpoint
from aqua_sim.sim.gestures import load_gestures

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]

# Clips of a water no training clip of the bundled model shows (a test water of the default
# dataset), at the size its training clips were rendered at (models/rrcommnet-cpu/README.md).
HELD_OUT_WATER = "pool_outdoor_sunny"
SIZE = (160, 128)
MESSAGES = ("no", "stop", "start_communication")  # named with p >= 0.9997 in evaluate


def test_export_compact_keeps_the_scores_in_half_the_bytes(
    tiny_checkpoint, dataset_root, tmp_path, capsys
):
    out = tmp_path / "compact.pt"
    assert main(["export", "--checkpoint", str(tiny_checkpoint), "--compact", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    blob = torch.load(out, map_location="cpu", weights_only=True)
    assert {"format", "config", "class_names", "model", "compacted_from"} <= set(blob)
    assert set(blob) <= {*COMPACT_KEYS, "model", "compacted_from"}  # no optimizer, no history
    assert "optimizer" not in blob and blob["compacted_from"]["dtype"] == "float16"
    floats = [v for v in blob["model"].values() if v.is_floating_point()]
    assert floats and all(v.dtype == torch.float16 for v in floats)
    source = torch.load(tiny_checkpoint, map_location="cpu", weights_only=True)
    source_bytes = sum(v.numel() * v.element_size() for v in source["model"].values())
    compact_bytes = sum(v.numel() * v.element_size() for v in blob["model"].values())
    assert compact_bytes < 0.55 * source_bytes

    # Same network, same classes; the scores of a generated clip agree to float16's precision.
    full, classes = model_from_checkpoint(load_checkpoint(tiny_checkpoint), tiny_checkpoint)
    half, half_classes = model_from_checkpoint(load_checkpoint(out), out)
    assert half_classes == classes and half.config == full.config
    assert next(half.parameters()).dtype == torch.float32
    record = rdata.open_dataset(dataset_root).split("train")[0]
    frames = torch.from_numpy(
        rdata.decode_all_frames(dataset_root / record.rel_path, crop_px=full.config.crop_px)
    )
    p_full, _, _ = reval.predict_frames(full, frames, classes=classes, crops=5)
    p_half, _, _ = reval.predict_frames(half, frames, classes=classes, crops=5)
    assert float((p_full - p_half).abs().max()) < 2e-2
    assert int(p_full.argmax()) == int(p_half.argmax())


def test_export_refusals(tiny_checkpoint, tmp_path, capsys):
    assert main(["export", "--checkpoint", str(tiny_checkpoint)]) == 2
    assert "--onnx OUT.onnx, --compact OUT.pt" in capsys.readouterr().err
    bad = tmp_path / "compact.bin"
    assert main(["export", "--checkpoint", str(tiny_checkpoint), "--compact", str(bad)]) == 2
    assert "must end in .pt" in capsys.readouterr().err and not bad.exists()


def test_the_model_card_names_the_shipped_file():
    import hashlib
    import re

    card = (BUNDLED_CHECKPOINT.parent / "README.md").read_text()
    (listed,) = re.findall(r"\| SHA-256 \| `([0-9a-f]{64})` \|", card)
    assert hashlib.sha256(BUNDLED_CHECKPOINT.read_bytes()).hexdigest() == listed, (
        "models/rrcommnet-cpu/rrcommnet-cpu.pt changed: update its card's figures and SHA-256"
    )


def test_bundled_model_loads_with_weights_only():
    blob = torch.load(BUNDLED_CHECKPOINT, map_location="cpu", weights_only=True)
    assert "optimizer" not in blob
    model, classes = model_from_checkpoint(load_checkpoint(BUNDLED_CHECKPOINT))
    labels = {g.label for g in load_gestures().values()}
    assert len(classes) == 15 and set(classes) <= labels  # the paper's 15 messages
    assert blob["options"]["model"] == "rrcommnet-cpu" and model.config.num_classes == 15


@pytest.fixture(scope="module")
def held_out_clips(tmp_path_factory):
    root = tmp_path_factory.mktemp("bundled") / "clips"
    report = generate_dataset(
        root,
        gestures=list(MESSAGES),
        conditions=[HELD_OUT_WATER],
        size=SIZE,
        workers=2,
        progress=False,
    )
    assert report.ok, report.summary()
    records = fmt.read_records(fmt.metadata_path(root, "test"))[0]
    return {r["label"]: root / "test" / r["file_name"] for r in records}


def test_predict_without_checkpoint_names_the_message(held_out_clips, capsys):
    assert len(held_out_clips) == len(MESSAGES)
    for label, clip in held_out_clips.items():
        assert main(["predict", str(clip), "--crops", "10"]) == 0
        named, probability = capsys.readouterr().out.splitlines()[0].split()
        assert named == label, f"{clip.name}: the bundled model said {named} ({probability})"


def test_evaluate_without_checkpoint_scores_the_bundled_model_here(
    held_out_clips, tmp_path, monkeypatch, capsys
):
    data = next(iter(held_out_clips.values())).parents[2]
    monkeypatch.chdir(tmp_path)
    before = sorted(BUNDLED_CHECKPOINT.parent.iterdir())
    argv = ["evaluate", "--data", str(data), "--crops", "5", "--no-progress", "--threads", "1"]
    assert main(argv) == 0
    assert "accuracy 100.00%" in capsys.readouterr().out
    report = json.loads((tmp_path / "eval_test" / "rrcommnet-cpu" / "metrics.json").read_text())
    assert report["checkpoint"] == str(BUNDLED_CHECKPOINT) and report["overall"]["clips"] == 3
    assert sorted(BUNDLED_CHECKPOINT.parent.iterdir()) == before  # nothing written into models/


def test_predict_without_checkpoint_says_where_the_bundled_model_should_be(
    held_out_clips, tmp_path
):
    root = data_root_copy(tmp_path / "root")  # gestures, waters, assets; no models/
    clip = next(iter(held_out_clips.values()))
    result = subprocess.run(
        [sys.executable, "-m", "aqua_sim.cli", "predict", str(clip)],
        cwd=Path(__file__).resolve().parent.parent,
        env=dict(os.environ, AQUA_SIM_ROOT=str(root)),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2, result.stderr
    assert "no --checkpoint given and the bundled model" in result.stderr
    assert str(root / "models" / "rrcommnet-cpu" / "rrcommnet-cpu.pt") in result.stderr
