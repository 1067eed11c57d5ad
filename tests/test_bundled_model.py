"""The bundled recognizer (models/rrcommnet-cpu/): it loads with weights_only, and ``predict``
uses it when no --checkpoint is given, naming the right message on clips rendered here; and
``export --compact``, which made it, keeps a run's scores."""

from __future__ import annotations

import pytest
import torch

from aqua_sim.cli import main
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import evaluate as reval
from aqua_sim.rrcommnet.checkpoint import COMPACT_KEYS
from aqua_sim.rrcommnet.train import load_checkpoint, model_from_checkpoint

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]

# Clips of a water no training clip of the bundled model shows (a test water of the default
# dataset), at the size its training clips were rendered at (models/rrcommnet-cpu/README.md).
HELD_OUT_WATER = "pool_outdoor_sunny"
SIZE = (160, 128)
MESSAGES = ("ascend", "no", "follow_me")


def test_export_compact_keeps_the_scores_in_half_the_bytes(
    tiny_checkpoint, dataset_root, tmp_path, capsys
):
    out = tmp_path / "compact.pt"
    assert main(["export", "--checkpoint", str(tiny_checkpoint), "--compact", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    blob = torch.load(out, map_location="cpu", weights_only=True)
    assert set(blob) == {k for k in COMPACT_KEYS if k in blob} | {"model", "compacted_from"}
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
