"""Whether ``predict --stream`` keeps up with a live camera: seconds of video per second of work.

Streams a video through ``stream.stream_video`` (decoding at the model's working size, a
window every ``--hop`` seconds, ``--crops`` crops) and prints the real-time factor (1 or more
keeps up), the median scoring time of one window and the share of the time spent decoding.
Without ``--video`` it writes a synthetic one first (a moving pattern at 320x256 and 30 fps,
the dataset's default size; the model's time does not depend on the pixels). The model is a
checkpoint or exported ``.onnx`` file (``--checkpoint``) or a variant with random weights
(``--model``).

Run alone on an idle machine (about a minute per run for ``rrcommnet-cpu``):
``.venv/bin/python benchmarks/bench_stream.py --model rrcommnet-cpu --threads 2``.
Figures go to BENCHMARKS.md with the load average and the CPU model.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from bench_trainer import load_average  # this folder is on sys.path when run as a script


def synthetic_video(path: Path, *, seconds: float, fps: float = 30.0) -> Path:
    """A smoothly moving colour pattern, 320x256 (cheap to encode, unlike noise)."""
    import numpy as np

    from aqua_sim.dataset import video

    y, x = np.mgrid[0:256, 0:320].astype(np.float32)

    def frames():
        for k in range(round(seconds * fps)):
            phase = 2 * np.pi * k / fps / 4
            r = 127 + 100 * np.sin(x / 40 + phase)
            g = 127 + 100 * np.sin(y / 30 - phase)
            b = 127 + 100 * np.sin((x + y) / 50 + 2 * phase)
            yield np.stack([r, g, b], axis=-1).astype(np.uint8)

    video.write_video(path, frames(), fps=fps)
    return path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--checkpoint", help="best.pt / last.pt of a run, or an .onnx file")
    source.add_argument("--model", help="a variant with random weights, e.g. rrcommnet-cpu")
    parser.add_argument("--video", help="a video to stream (default: a synthetic one)")
    parser.add_argument("--seconds", type=float, default=60.0, help="synthetic video length")
    parser.add_argument("--window", type=float, default=5.0, help="window (s, default 5)")
    parser.add_argument("--hop", type=float, default=0.5, help="hop (s, default 0.5)")
    parser.add_argument("--crops", type=int, default=1, choices=(1, 5, 10))
    parser.add_argument("--threads", type=int, default=0, help="threads (0: one per core)")
    args = parser.parse_args()

    import torch

    from aqua_sim.rrcommnet import runtime, stream
    from aqua_sim.rrcommnet.export import load_recognizer
    from aqua_sim.rrcommnet.model import build_rrcommnet, get_config

    runtime.tune_glibc_malloc()
    runtime.set_threads(args.threads)
    if args.checkpoint:
        model, classes = load_recognizer(args.checkpoint, threads=args.threads)
        name = args.checkpoint
    else:
        torch.manual_seed(0)
        model = build_rrcommnet(config=get_config(args.model, num_classes=15)).eval()
        classes, name = [f"M{i}" for i in range(15)], f"{args.model} (random weights)"
    device = torch.device("cpu")
    model = stream.prepare(model, device)
    with tempfile.TemporaryDirectory() as tmp:
        path = (
            Path(args.video)
            if args.video
            else synthetic_video(Path(tmp) / "stream.mp4", seconds=args.seconds)
        )
        t0 = time.perf_counter()
        frames = sum(1 for _ in stream.iter_frames(path, crop_px=model.config.crop_px))
        decode_s = time.perf_counter() - t0
        print(f"load average at start: {load_average()}")
        result = stream.stream_video(
            model,
            path,
            classes=classes,
            window_s=args.window,
            hop_s=args.hop,
            crops=args.crops,
            device=device,
        )
    per_window = statistics.median(w.compute_s for w in result.windows)
    print(
        f"{name}, {torch.get_num_threads()} threads: {result.duration_s:.1f} s of video "
        f"({frames} frames), window {args.window:g} s every {args.hop:g} s, {args.crops} "
        f"crop(s): {len(result.windows)} windows in {result.wall_s:.1f} s = "
        f"{result.real_time_factor:.2f}x real time; one window {1000 * per_window:.0f} ms "
        f"(median); decoding alone {decode_s:.1f} s "
        f"({100 * decode_s / result.wall_s:.0f}% of the streaming time)"
    )
    print(f"load average at end: {load_average()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
