"""Latency of one RRCommNet input in torch and in onnxruntime: 10 crops, 1 crop, and per frame.

One input is ``num_frames`` frames (a window of ``num_frames * frame_step`` source frames, or
the whole clip for a whole-clip model), cropped and normalised as ``predict`` does. "10-crop"
times the paper's test input (a batch of 10 crops, ``evaluate.predict_frames``); "1-crop" the
centre crop alone (what a robot that cannot spare 10x would run); "per frame" is the 1-crop
time divided by the source frames the input spans, the cost per camera frame of recognising
back-to-back windows. Crop and normalisation are timed with the forward pass, decoding is not.
The network's time does not depend on the pixels, so random frames are used.

The model is a checkpoint (``--checkpoint``) or a variant with random weights (``--model``);
it is exported to ONNX in a temporary folder first. Each figure is the median of
``--repeats`` runs after one warm-up, torch and onnxruntime alternating.

Run alone on an idle machine (a few minutes for ``rrcommnet-cpu``):
``.venv/bin/python benchmarks/bench_export.py --model rrcommnet-cpu --threads 2``.
Figures go to BENCHMARKS.md with the load average and the CPU model.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from bench_trainer import load_average  # this folder is on sys.path when run as a script


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--checkpoint", help="best.pt or last.pt of a run")
    source.add_argument("--model", help="a variant with random weights, e.g. rrcommnet-cpu")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs of each (default 5)")
    parser.add_argument("--threads", type=int, default=0, help="threads (0: one per core)")
    args = parser.parse_args()

    import numpy as np
    import torch

    from aqua_sim.rrcommnet import data as rdata
    from aqua_sim.rrcommnet import export, runtime
    from aqua_sim.rrcommnet.model import build_rrcommnet, get_config
    from aqua_sim.rrcommnet.train import load_checkpoint, model_from_checkpoint

    runtime.tune_glibc_malloc()
    runtime.set_threads(args.threads)
    threads = torch.get_num_threads()
    if args.checkpoint:
        model, classes = model_from_checkpoint(load_checkpoint(args.checkpoint))
        name = args.checkpoint
    else:
        torch.manual_seed(0)
        model = build_rrcommnet(config=get_config(args.model, num_classes=15)).eval()
        classes, name = [f"M{i}" for i in range(15)], f"{args.model} (random weights)"
    config = model.config
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.onnx"
        export.export_onnx(model, classes, path)
        onnx_model = export.OnnxRecognizer(path, threads=threads)
        torch_model = runtime.prepare_model(model, torch.device("cpu"), channels_last=True)
        width, height = rdata.working_size(320, 256, config.crop_px)
        rng = np.random.default_rng(0)
        frames = torch.from_numpy(
            rng.integers(0, 256, (config.num_frames, height, width, 3), dtype=np.uint8)
        )
        ten = rdata.TenCropTransform(crop_px=config.crop_px, input_norm=config.input_norm)
        one = rdata.CenterCropTransform(crop_px=config.crop_px, input_norm=config.input_norm)
        inputs = {"10-crop": lambda: ten(frames), "1-crop": lambda: one(frames)[None]}

        def timed(net, make) -> float:
            t0 = time.perf_counter()
            with torch.no_grad():
                net(make())
            return time.perf_counter() - t0

        span = config.window_frames if config.temporal_sampling == "window" else config.num_frames
        print(f"load average at start: {load_average()}")
        print(
            f"{name}: input [{config.num_frames}, 3, {config.crop_px}, {config.crop_px}], "
            f"{threads} threads, float32, median of {args.repeats}"
        )
        print(f"| runtime | 10-crop (s) | 1-crop (s) | per frame, 1-crop (ms, {span} frames) |")
        print("|:---|---:|---:|---:|")
        results = {}
        for crops, make in inputs.items():
            for net in (torch_model, onnx_model):
                timed(net, make)  # warm-up: first-call allocations, oneDNN / ORT kernel choice
            runs = {"torch": [], "onnxruntime": []}
            for _ in range(args.repeats):
                runs["torch"].append(timed(torch_model, make))
                runs["onnxruntime"].append(timed(onnx_model, make))
            for runtime_name, seconds in runs.items():
                results[runtime_name, crops] = statistics.median(seconds)
        for runtime_name in ("torch", "onnxruntime"):
            ten_s, one_s = results[runtime_name, "10-crop"], results[runtime_name, "1-crop"]
            print(f"| {runtime_name} | {ten_s:.3f} | {one_s:.3f} | {1000 * one_s / span:.1f} |")
        print(f"load average at end: {load_average()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
