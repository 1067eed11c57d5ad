"""A trained RRCommNet as an ONNX file for a robot-side runtime, and that file run again here.

The exported graph is the network alone: normalised crops ``[batch, num_frames, 3, crop_px,
crop_px]`` (float32) in, message scores (logits) ``[batch, num_classes]`` out, the batch
dimension free. Crops, normalisation, averaging over crops and the softmax stay outside it, as
in ``evaluate.predict_frames``, so the same preprocessing feeds both (docs/export.md says it
step by step). What a robot-side program needs to prepare that input (classes, frames, crop
size, normalisation) is written into the file's metadata under ``aqua_sim`` as JSON.

onnx, onnxscript (torch's exporter) and onnxruntime are the optional ``export`` extra; they are
imported inside the functions, so the rest of aqua-sim runs without them.
"""

from __future__ import annotations

import json
import logging
import warnings
from pathlib import Path

import numpy as np
import torch

from aqua_sim.io import atomic_open
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet.model import RRCommNet, RRCommNetConfig

EXPORT_FORMAT = "aqua-sim-rrcommnet-onnx/1"
METADATA_KEY = "aqua_sim"
INPUT_NAME, OUTPUT_NAME = "clips", "scores"
OPSET = 18
_MISSING_EXTRA = "pip install 'aqua_sim[export]' (onnx, onnxscript and onnxruntime)"


def _require(module: str):
    try:
        return __import__(module)
    except ImportError:
        raise ImportError(f"{module} is not installed: {_MISSING_EXTRA}") from None


def preprocessing(config: RRCommNetConfig, classes) -> dict:
    """What turns camera frames into this network's input, as data (docs/export.md)."""
    return {
        "input": f"float32 [batch, {config.num_frames}, 3, {config.crop_px}, {config.crop_px}]",
        "pixel_range": [0.0, 255.0],
        "channel_order": "RGB",
        "working_short_side_px": round(config.crop_px / rdata.TEST_RESIZE_RATIO),
        "crop_px": config.crop_px,
        "num_frames": config.num_frames,
        "frame_step": config.frame_step,
        "temporal_sampling": config.temporal_sampling,
        "input_norm": config.input_norm,
        "pixel_mean": list(rdata.PIXEL_MEAN),
        "clip_std_floor": rdata.CLIP_STD_FLOOR,
        "mirror_permutation": rdata.mirror_permutation(classes),
    }


def model_metadata(model: RRCommNet, classes) -> dict:
    """The ``aqua_sim`` metadata entry: format, class names, model config and preprocessing."""
    return {
        "format": EXPORT_FORMAT,
        "classes": list(classes),
        "config": model.config.to_dict(),
        "preprocessing": preprocessing(model.config, classes),
    }


def export_onnx(model: RRCommNet, classes, path: str | Path, *, opset: int = OPSET) -> dict:
    """Write ``model`` (float32, eval mode) to ``path`` as ONNX, whole or not at all.

    Uses torch's ``torch.export``-based exporter with a free batch dimension. Returns the
    metadata written into the file.
    """
    onnx = _require("onnx")
    _require("onnxscript")
    model = model.float().eval()
    config = model.config
    example = torch.zeros(2, config.num_frames, 3, config.crop_px, config.crop_px)
    exporter_log = logging.getLogger("torch.onnx")
    level = exporter_log.level
    # The exporter's notes about its own internals (torchvision ops it skips, ...) are noise here.
    exporter_log.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            program = torch.onnx.export(
                model,
                (example,),
                input_names=[INPUT_NAME],
                output_names=[OUTPUT_NAME],
                dynamic_shapes=({0: torch.export.Dim("batch")},),
                opset_version=opset,
                dynamo=True,
                external_data=False,
                verbose=False,
            )
    finally:
        exporter_log.setLevel(level)
    proto = program.model_proto
    meta = model_metadata(model, classes)
    entry = proto.metadata_props.add()
    entry.key, entry.value = METADATA_KEY, json.dumps(meta)
    with atomic_open(path, "wb") as f:
        onnx.save_model(proto, f)
    return meta


class OnnxRecognizer:
    """An exported RRCommNet run by onnxruntime, called like the torch model:
    ``recognizer(clips)`` -> scores, with ``config`` and ``classes`` read from its metadata, so
    ``evaluate.predict_frames`` and the streaming recognizer run it unchanged."""

    def __init__(self, path: str | Path, *, threads: int = 0):
        ort = _require("onnxruntime")
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"ONNX model not found: {path}")
        options = ort.SessionOptions()
        if threads:
            options.intra_op_num_threads = threads
            options.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(
                str(path), options, providers=["CPUExecutionProvider"]
            )
        except Exception as exc:  # onnxruntime raises its own exception types
            raise ValueError(f"cannot load ONNX model {path}: {exc}") from None
        raw = self.session.get_modelmeta().custom_metadata_map.get(METADATA_KEY)
        meta = json.loads(raw) if raw else {}
        if meta.get("format") != EXPORT_FORMAT:
            raise ValueError(
                f"{path} is not an RRCommNet exported by `aqua-sim export` (no {METADATA_KEY!r} "
                f"metadata of format {EXPORT_FORMAT})"
            )
        self.path, self.metadata = path, meta
        self.config = RRCommNetConfig.from_dict(meta["config"])
        self.classes = list(meta["classes"])

    def eval(self) -> OnnxRecognizer:
        return self

    def __call__(self, clips: torch.Tensor) -> torch.Tensor:
        array = np.ascontiguousarray(clips.detach().cpu().numpy(), dtype=np.float32)
        (scores,) = self.session.run([OUTPUT_NAME], {INPUT_NAME: array})
        return torch.from_numpy(scores)


def is_onnx(path: str | Path) -> bool:
    return Path(path).suffix.lower() == ".onnx"


def load_recognizer(path: str | Path, *, threads: int = 0):
    """A torch checkpoint (``.pt``: the network in eval mode on the CPU) or an exported
    ``.onnx`` file (an ``OnnxRecognizer``), with its class names."""
    if is_onnx(path):
        recognizer = OnnxRecognizer(path, threads=threads)
        return recognizer, recognizer.classes
    from aqua_sim.rrcommnet.train import load_checkpoint, model_from_checkpoint

    return model_from_checkpoint(load_checkpoint(path), path)
