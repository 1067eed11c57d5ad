"""``aqua-sim export``: the ONNX file onnxruntime runs gives torch's scores on generated clips."""

from __future__ import annotations

import json

import numpy as np
import onnx
import pytest
import torch
from helpers import TINY_LABELS

from aqua_sim.cli import main
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import evaluate as reval
from aqua_sim.rrcommnet import export
from aqua_sim.rrcommnet.train import load_checkpoint, model_from_checkpoint

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]


@pytest.fixture(scope="module")
def exported(tiny_checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "tiny.onnx"
    assert main(["export", "--checkpoint", str(tiny_checkpoint), "--onnx", str(out)]) == 0
    return out


def _clip_frames(dataset_root, config):
    record = rdata.open_dataset(dataset_root).split("train")[0]
    return rdata.decode_all_frames(dataset_root / record.rel_path, crop_px=config.crop_px)


def test_onnxruntime_matches_torch_on_generated_clips(tiny_checkpoint, exported, dataset_root):
    model, classes = model_from_checkpoint(load_checkpoint(tiny_checkpoint), tiny_checkpoint)
    recognizer = export.OnnxRecognizer(exported, threads=1)
    assert recognizer.classes == classes
    assert set(TINY_LABELS) <= set(classes)
    assert recognizer.config == model.config
    frames = torch.from_numpy(_clip_frames(dataset_root, model.config))
    # The 10-crop input of the first window, exactly as predict and evaluate build it.
    window = rdata.model_test_chunks(len(frames), model.config)[0]
    batch = rdata.TenCropTransform(crop_px=model.config.crop_px, input_norm="dataset")(
        frames[torch.from_numpy(window)]
    )
    with torch.no_grad():
        expected = model(batch)
    got = recognizer(batch)
    assert got.shape == expected.shape == (10, len(classes))
    assert float((got - expected).abs().max()) < 1e-4
    # The whole protocol (all windows, crops, mirror permutation, softmax) agrees too.
    p_torch, _, windows = reval.predict_frames(model, frames, classes=classes)
    p_onnx, _, windows_onnx = reval.predict_frames(recognizer, frames, classes=classes)
    assert windows == windows_onnx
    assert float((p_torch - p_onnx).abs().max()) < 1e-4


def test_metadata_says_how_to_prepare_the_input(exported, tiny_checkpoint):
    meta = json.loads(
        {p.key: p.value for p in onnx.load(str(exported)).metadata_props}[export.METADATA_KEY]
    )
    config = load_checkpoint(tiny_checkpoint)["config"]
    assert meta["format"] == export.EXPORT_FORMAT
    assert meta["classes"] == load_checkpoint(tiny_checkpoint)["class_names"]
    pre = meta["preprocessing"]
    assert (pre["num_frames"], pre["crop_px"]) == (config["num_frames"], config["crop_px"])
    assert pre["input_norm"] == config["input_norm"]
    assert pre["working_short_side_px"] == rdata.working_size(640, 480, config["crop_px"])[1]
    assert pre["pixel_mean"] == list(rdata.PIXEL_MEAN)
    session_input = export.OnnxRecognizer(exported).session.get_inputs()[0]
    assert session_input.name == export.INPUT_NAME
    side = config["crop_px"]
    assert session_input.shape[1:] == [config["num_frames"], 3, side, side]


def test_predict_runs_the_onnx_file_like_the_checkpoint(
    tiny_checkpoint, exported, dataset_root, capsys
):
    clip = dataset_root / rdata.open_dataset(dataset_root).split("train")[0].rel_path
    assert main(["predict", str(clip), "--checkpoint", str(tiny_checkpoint), "--top", "3"]) == 0
    from_torch = capsys.readouterr().out.split()
    assert main(["predict", str(clip), "--checkpoint", str(exported), "--top", "3"]) == 0
    from_onnx = capsys.readouterr().out.split()
    assert from_onnx[::2] == from_torch[::2]  # the same messages in the same order
    np.testing.assert_allclose(
        [float(v) for v in from_onnx[1::2]], [float(v) for v in from_torch[1::2]], atol=2e-3
    )


def test_refuses_a_file_that_is_not_an_exported_rrcommnet(tmp_path, exported, capsys):
    plain = onnx.load(str(exported))
    del plain.metadata_props[:]
    path = tmp_path / "plain.onnx"
    onnx.save_model(plain, str(path))
    with pytest.raises(ValueError, match="not an RRCommNet exported"):
        export.OnnxRecognizer(path)
    assert main(["export", "--checkpoint", str(tmp_path / "none.pt"), "--onnx", "x.onnx"]) == 2
    assert "checkpoint not found" in capsys.readouterr().err
