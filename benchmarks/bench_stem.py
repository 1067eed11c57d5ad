"""Cost of training the stem convolution in float32 under CPU bfloat16 autocast.

The trainer computes conv1 (3 channels in, 7x7x7) in float32 whenever a gradient may follow,
because oneDNN's bfloat16 weight gradient of it corrupts the heap for some shapes
(``ResNeXt3DBackbone.stem_conv``). This times one training step (forward, backward, AdamW) of
a batch of ``--batch`` clips of ``--model`` (default ``rrcommnet-cpu``) in bfloat16 autocast +
channels-last 3D, with the stem in float32 (what the trainer does) and in bfloat16 (the stem
left to autocast, at frame counts where that does not crash), alternating the two in one
process so that the machine's load falls on both alike. Prints medians over ``--repeats``
steps after two warm-up steps, and their ratio. Only meaningful on a CPU with native bfloat16
(AVX-512 BF16 or AMX).

Run: ``.venv/bin/python benchmarks/bench_stem.py`` (about 2 minutes on 2 cores; ``--model
rrcommnet --frames 64 --repeats 3`` about 5). Figures go to BENCHMARKS.md ("bfloat16 on
an AVX-512 BF16 EPYC"), with the load average.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time


def time_steps(model_name: str, frames: int, batch: int, repeats: int) -> dict[str, list]:
    """Seconds per training step with the stem in float32 and in bfloat16, alternated."""
    import torch
    import torch.nn.functional as F

    from aqua_sim.rrcommnet.model import build_rrcommnet, get_config

    torch.manual_seed(0)
    config = get_config(model_name, num_classes=15, num_frames=frames)
    model = build_rrcommnet(config=config).train().to(memory_format=torch.channels_last_3d)
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4)
    clips = torch.randn(batch, frames, 3, config.crop_px, config.crop_px)
    labels = torch.arange(batch) % 15
    backbone = model.backbone
    stems = {"float32": backbone.stem_conv, "bfloat16": lambda x: backbone.conv1(x)}
    times: dict[str, list[float]] = {name: [] for name in stems}
    for i in range(2 + repeats):  # two warm-up rounds
        for name, stem in stems.items():
            backbone.stem_conv = stem
            t0 = time.perf_counter()
            with torch.autocast("cpu", dtype=torch.bfloat16):
                loss = F.cross_entropy(model(clips).float(), labels)
            loss.backward()
            optimizer.step()
            optimizer.zero_grad(set_to_none=True)
            if i >= 2:
                times[name].append(time.perf_counter() - t0)
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", default="rrcommnet-cpu", help="variant (default rrcommnet-cpu)")
    parser.add_argument("--frames", type=int, nargs="+", default=[16, 32])
    parser.add_argument("--batch", type=int, default=8, help="training batch (default 8)")
    parser.add_argument("--repeats", type=int, default=7, help="timed steps of each (default 7)")
    args = parser.parse_args()

    from aqua_sim.rrcommnet import runtime

    runtime.tune_glibc_malloc()
    runtime.set_threads(0)
    native = runtime.cpu_has_native_bf16() and runtime.cpu_has_bf16_kernels()
    print(f"load average {os.getloadavg()[0]:.2f}, native bfloat16: {native}")
    print("| model | frames | stem float32 (s/step) | stem bfloat16 (s/step) | ratio |")
    print("|---|---:|---:|---:|---:|")
    for frames in args.frames:
        times = time_steps(args.model, frames, args.batch, args.repeats)
        a, b = (statistics.median(times[k]) for k in ("float32", "bfloat16"))
        print(f"| {args.model} | {frames} | {a:.3f} | {b:.3f} | {a / b:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
