"""Speed of the RRCommNet trainer on this machine: training steps, 10-crop inference, loading.

Prints, as medians over ``--repeats`` timed runs after one warm-up run:

* the time of one training step (forward, backward, AdamW) of a batch of ``--batch`` clips,
  for RRCommNet (64 x 112 x 112), RRCommNet-Skip (32 x 112 x 112) and the CPU variant
  (``rrcommnet-cpu``, 32 x 64 x 64), in float32 (default layout and channels-last 3D) and in
  bfloat16 autocast + channels-last (only where the CPU has oneDNN's bfloat16 kernels: without
  them it is over 100x slower). The trainer's column is its CPU default, float32 +
  channels-last (bfloat16 is ``--bf16``'s, and only where the CPU has it natively);
* the time of the paper's test input, one window in 10 crops (a ``[10, T, 3, s, s]`` batch),
  for the same models and precisions;
* the effect of glibc's allocator settings on the full model's training step (off, set at run
  time with ``mallopt`` as the trainer does, or set with ``MALLOC_*`` environment variables);
* data loading: clips/s decoded and augmented for training (``TrainClips``), in this process
  and through a DataLoader with 1 and 2 workers.

Every measurement runs in a fresh subprocess, so allocator state and thread pools of one do not
leak into the next. Data loading reads ``--data`` (a dataset made by ``generate.py``) or, by
default, renders a small one (3 messages x 2 conditions at 320 x 256, full-length clips) with
the real generator into a temporary folder.

Run: ``.venv/bin/python benchmarks/bench_trainer.py`` (about 15 minutes on 2 cores), or
``--quick`` (about 2 minutes: the CPU variant only, 2 repeats, data loading on 6 clips);
``--frames N`` measures every model at N frames per input (``aqua-sim train --frames``).
Figures go to BENCHMARKS.md ("RRCommNet trainer"), with the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

_MALLOC_ENV = {"MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": "68719476736"}
MODELS = ("rrcommnet", "rrcommnet-skip", "rrcommnet-cpu")
# float32, float32 + channels-last 3D, bfloat16 autocast + channels-last 3D
PRECISIONS = ("fp32", "fp32-cl", "bf16")


def model_config(args, model: str, **overrides):
    """The variant's config for 15 messages, at ``--frames`` frames per input when given."""
    from aqua_sim.rrcommnet.model import get_config

    if args.frames is not None:
        overrides["num_frames"] = args.frames
    return get_config(model, num_classes=15, **overrides)


def _cells(row: dict) -> str:
    """Seconds per precision as table cells, "n/a" for one not measured on this CPU."""
    return " | ".join(f"{row[p]:.2f}" if p in row else "n/a" for p in PRECISIONS)


def load_average() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


# --- one measurement, in a child process --------------------------------------------------------


def _child_model(args) -> dict:
    import torch
    import torch.nn.functional as F

    from aqua_sim.rrcommnet import runtime
    from aqua_sim.rrcommnet.model import build_rrcommnet

    if args.malloc == "mallopt":
        runtime.tune_glibc_malloc()
    runtime.set_threads(args.threads)
    torch.manual_seed(0)
    config = model_config(args, args.model)
    model = runtime.prepare_model(
        build_rrcommnet(config=config), torch.device("cpu"), channels_last=args.precision != "fp32"
    )
    dtype = torch.bfloat16 if args.precision == "bf16" else None
    shape = (config.num_frames, 3, config.crop_px, config.crop_px)
    times = []
    if args.task == "train":
        optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4)
        clips = torch.randn(args.batch, *shape)
        labels = torch.randint(0, 15, (args.batch,))
        model.train()
        for _ in range(args.repeats + 1):
            t0 = time.perf_counter()
            with runtime.autocast(torch.device("cpu"), dtype):
                loss = F.cross_entropy(model(clips).float(), labels)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            times.append(time.perf_counter() - t0)
    else:
        batch = torch.randn(10, *shape)  # one window in 10 crops
        model.eval()
        with torch.no_grad():
            for _ in range(args.repeats + 1):
                t0 = time.perf_counter()
                with runtime.autocast(torch.device("cpu"), dtype):
                    model(batch).float().softmax(-1)
                times.append(time.perf_counter() - t0)
    return {"times_s": times[1:], "params": sum(p.numel() for p in model.parameters())}


def _child_data(args) -> dict:
    from torch.utils.data import DataLoader

    from aqua_sim.rrcommnet import data as rdata

    dataset = rdata.open_dataset(args.data)
    records = dataset.split("train")
    records = records[:: max(1, len(records) // args.clips)][: args.clips]  # spread over messages
    overrides = {"temporal_sampling": args.sampling} if args.sampling else {}
    config = model_config(args, args.model, **overrides)
    clips = rdata.TrainClips.for_model(records, dataset.classes, config, seed=0)
    rates = []
    for epoch in range(args.repeats + 1):
        sampler = rdata.EpochSampler(len(records), seed=0)
        sampler.set_epoch(epoch)
        t0 = time.perf_counter()
        if args.workers == 0:
            count = sum(1 for key in sampler if clips[key] is not None)
        else:
            loader = DataLoader(
                clips,
                batch_size=1,
                sampler=sampler,
                num_workers=args.workers,
                worker_init_fn=rdata.worker_init,
                prefetch_factor=4,
            )
            count = sum(len(y) for _, y in loader)
        rates.append(count / (time.perf_counter() - t0))
    frames = sum(r.frames for r in records) / len(records)
    return {"clips_per_s": rates[1:], "mean_clip_frames": frames}


def run_child(argv: list[str], *, env_extra: dict | None = None, timeout_s: float = 1800) -> dict:
    env = dict(os.environ, **(env_extra or {}))
    cmd = [sys.executable, os.path.abspath(__file__), "--child", *argv]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout_s)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


# --- the report ----------------------------------------------------------------------------------


def make_dataset(quick: bool) -> str:
    from aqua_sim.dataset import generate_dataset

    out = os.path.join(tempfile.mkdtemp(prefix="bench_trainer_"), "data")
    gestures = ["yes", "danger", "u_turn"]
    conditions = ["pool_training_tank"] if quick else ["pool_training_tank", "ocean_kelp_forest"]
    print(
        f"rendering a benchmark dataset ({len(gestures) * len(conditions)} clips, 320x256) "
        f"into {out} ...",
        file=sys.stderr,
    )
    report = generate_dataset(
        out, gestures=gestures, conditions=conditions, instances=1, workers=2, progress=False
    )
    if not report.ok:
        raise RuntimeError(report.summary())
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="CPU variant only, 2 repeats")
    parser.add_argument("--repeats", type=int, help="timed runs per figure (default 3, quick 2)")
    parser.add_argument("--batch", type=int, default=8, help="training batch (default 8)")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: one per core)")
    parser.add_argument("--data", help="a generated dataset for the loading figures")
    parser.add_argument(
        "--frames", type=int, help="frames per input for every model (default: each variant's)"
    )
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--task", choices=("train", "infer", "data"), help=argparse.SUPPRESS)
    parser.add_argument("--model", default="rrcommnet-cpu", help=argparse.SUPPRESS)
    parser.add_argument("--precision", default="bf16", choices=PRECISIONS, help=argparse.SUPPRESS)
    parser.add_argument("--malloc", default="mallopt", help=argparse.SUPPRESS)
    parser.add_argument("--workers", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--clips", type=int, default=6, help=argparse.SUPPRESS)
    parser.add_argument("--sampling", help=argparse.SUPPRESS)  # the variant's when not given
    args = parser.parse_args()
    repeats = args.repeats or (2 if args.quick else 3)

    if args.child:
        args.repeats = repeats
        result = _child_data(args) if args.task == "data" else _child_model(args)
        print(json.dumps(result))
        return 0

    import torch

    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads by default, "
        f"{os.cpu_count()} cores, CPU capability {torch.backends.cpu.get_cpu_capability()}"
    )
    print(f"load average at start: {load_average()}")
    from aqua_sim.rrcommnet import runtime

    # bf16 is measured where oneDNN has kernels for it (native or emulated); the trainer's
    # column is its CPU default, float32 + channels-last (bfloat16 only with --bf16).
    precisions = PRECISIONS if runtime.cpu_has_bf16_kernels() else PRECISIONS[:2]
    trainer = "fp32-cl"
    if "bf16" not in precisions:
        print("no oneDNN bfloat16 kernels on this CPU: bf16 not measured (--bf16 runs fp32)")
    elif runtime.autocast_dtype(torch.device("cpu"), cpu_bf16=True) is None:
        print("bfloat16 is emulated on this CPU (no AVX-512 BF16 or AMX): --bf16 runs fp32")
    common = ["--repeats", str(repeats), "--threads", str(args.threads)]
    if args.frames is not None:
        common += ["--frames", str(args.frames)]
        print(f"every model at {args.frames} frames per input (--frames)")
    models = ("rrcommnet-cpu",) if args.quick else MODELS

    print(f"\n## Training step, batch {args.batch} (median of {repeats}, seconds)")
    print(
        "| model | params | float32 | float32 + channels-last | bf16 + channels-last | "
        "trainer's vs float32 | s per clip (trainer's) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for model in models:
        row = {}
        for precision in precisions:
            r = run_child(
                [
                    "--task",
                    "train",
                    "--model",
                    model,
                    "--precision",
                    precision,
                    "--batch",
                    str(args.batch),
                    *common,
                ]
            )
            row[precision], params = statistics.median(r["times_s"]), r["params"]
        print(
            f"| {model} | {params / 1e6:.2f} M | {_cells(row)} | "
            f"{row['fp32'] / row[trainer]:.2f}x | {row[trainer] / args.batch:.3f} |",
            flush=True,
        )
    print(f"(load average now {load_average()})")

    print(f"\n## One window in 10 crops, inference (median of {repeats}, seconds)")
    print(
        "| model | input | float32 | float32 + channels-last | bf16 + channels-last | "
        "trainer's vs float32 |"
    )
    print("|---|---|---:|---:|---:|---:|")
    for model in models:
        c = model_config(args, model)
        row = {}
        for precision in precisions:
            r = run_child(["--task", "infer", "--model", model, "--precision", precision, *common])
            row[precision] = statistics.median(r["times_s"])
        print(
            f"| {model} | 10 x {c.num_frames} x {c.crop_px}^2 | {_cells(row)} | "
            f"{row['fp32'] / row[trainer]:.2f}x |",
            flush=True,
        )
    print(f"(load average now {load_average()})")

    malloc_model = "rrcommnet-cpu" if args.quick else "rrcommnet"
    print(f"\n## glibc allocator, {malloc_model} training step, {trainer} (median of {repeats}, s)")
    print("| allocator | seconds | vs default |")
    print("|---|---:|---:|")
    base = None
    for mode, env in (
        ("default", None),
        ("mallopt (trainer)", None),
        ("MALLOC_* env", _MALLOC_ENV),
    ):
        malloc = "mallopt" if mode.startswith("mallopt") else "off"
        r = run_child(
            [
                "--task",
                "train",
                "--model",
                malloc_model,
                "--precision",
                trainer,
                "--batch",
                str(args.batch),
                "--malloc",
                malloc,
                *common,
            ],
            env_extra=env,
        )
        t = statistics.median(r["times_s"])
        base = base or t
        print(f"| {mode} | {t:.2f} | {base / t:.2f}x |", flush=True)
    print(f"(load average now {load_average()})")

    data = args.data or make_dataset(args.quick)
    clips = 6 if args.quick else 30  # fewer, and the worker start-up dominates
    print(f"\n## Data loading, decoded + augmented training clips/s (median of {repeats})")
    print("| input | in process | 1 worker | 2 workers | mean clip length |")
    print("|---|---:|---:|---:|---:|")
    for model in ("rrcommnet-cpu",) if args.quick else ("rrcommnet", "rrcommnet-cpu"):
        row, frames = {}, 0
        for workers in (0, 1, 2):
            r = run_child(
                [
                    "--task",
                    "data",
                    "--model",
                    model,
                    "--data",
                    data,
                    "--workers",
                    str(workers),
                    "--clips",
                    str(clips),
                    *common,
                ]
            )
            row[workers], frames = statistics.median(r["clips_per_s"]), r["mean_clip_frames"]
        c = model_config(args, model)
        print(
            f"| {model} ({c.num_frames} x {c.crop_px}^2) | {row[0]:.1f} | {row[1]:.1f} | "
            f"{row[2]:.1f} | {frames:.0f} frames |",
            flush=True,
        )
    if not args.data:  # the dataset this run rendered
        shutil.rmtree(os.path.dirname(data), ignore_errors=True)
    print(f"\nload average at end: {load_average()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
