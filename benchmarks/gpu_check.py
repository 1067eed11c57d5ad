"""One short check of the GPU path: rendering speed, one training step and one 10-crop
inference of the paper's two models, and peak GPU memory. Run it through ``gpu_check.sh``,
which sets ``MUJOCO_GL=egl`` and a time limit; it prints:

* the machine: torch and the CUDA device it sees, the GL back end and its renderer string
  (on a GPU it should name the NVIDIA card, not Mesa's llvmpipe);
* rendering, one renderer in this process, one condition: frames/s of GL alone (MuJoCo's render
  and read-back) and of render-only (GL plus the robot box and the underwater image formation,
  ``benchmarks/bench_render.measure``); end to end, ``generate_dataset`` of a fixed workload
  with ``--render-workers`` processes (simulation, rendering, image formation, encoding,
  writing), frames/s by wall clock;
* for ``rrcommnet`` and ``rrcommnet-skip``: one training step of ``--batch`` clips (forward,
  backward, AdamW, through the trainer's ``train_one_epoch``, with the precision the trainer
  picks: AMP on CUDA) and one 10-crop inference of a 64-frame chunk (``evaluate.predict_frames``,
  the paper's protocol; its 1.45 s per clip was on a Xeon CPU), medians of ``--repeats`` after
  a warm-up;
* peak GPU memory: torch's peak per model and part, and the whole card's (``nvidia-smi``,
  sampled every 0.2 s) per part.

``--tiny`` shrinks everything to what a CPU runs in a minute or two (8 frames at 48 px, a few
rendered frames), to check the script where there is no GPU; its figures mean nothing.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager

MODELS = ("rrcommnet", "rrcommnet-skip")


class CardMemory:
    """The most memory ``nvidia-smi`` reports in use on one GPU while sampling (MiB)."""

    def __init__(self, index: int):
        self.index, self.peak_mib, self._stop = index, None, threading.Event()
        self._thread = None

    def _sample(self) -> int | None:
        try:
            out = subprocess.run(
                ["nvidia-smi", "--query-gpu=memory.used", "--format=csv,noheader,nounits",
                 "-i", str(self.index)],
                capture_output=True, text=True, timeout=10,
            ).stdout  # fmt: skip
            return int(out.strip().splitlines()[0])
        except (OSError, ValueError, IndexError, subprocess.TimeoutExpired):
            return None

    def _run(self) -> None:
        while not self._stop.is_set():
            used = self._sample()
            if used is not None:
                self.peak_mib = max(used, self.peak_mib or 0)
            self._stop.wait(0.2)

    @contextmanager
    def sampling(self):
        if shutil.which("nvidia-smi") is None:
            yield self
            return
        self.peak_mib, self._stop = None, threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        try:
            yield self
        finally:
            self._stop.set()
            self._thread.join()

    def text(self) -> str:
        return "n/a (no nvidia-smi)" if self.peak_mib is None else f"{self.peak_mib} MiB"


def _gib(nbytes: int) -> str:
    return f"{nbytes / 2**30:.2f} GiB"


def machine(device) -> None:
    import torch

    print(f"torch {torch.__version__}, CUDA {torch.version.cuda or 'none'}; device {device}")
    if device.type == "cuda":
        props = torch.cuda.get_device_properties(device)
        print(
            f"GPU: {props.name}, {_gib(props.total_memory)}, bf16 {torch.cuda.is_bf16_supported()}"
        )
    print(
        f"{os.cpu_count()} CPU cores; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}"
    )


def gl_renderer() -> str:
    """The GL back end this process uses and the renderer string of a context made with it."""
    from aqua_sim.render import gl

    context = gl.make_context(16, 16)
    try:
        from OpenGL import GL

        name = GL.glGetString(GL.GL_RENDERER)
        name = name.decode() if isinstance(name, bytes) else str(name)
    except Exception as exc:  # PyOpenGL missing or no current context: say so, go on
        name = f"unknown ({type(exc).__name__})"
    finally:
        context.free()
    return f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '?')}, GL_RENDERER {name}"


def rendering(args, memory: CardMemory) -> None:
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_render import measure

    from aqua_sim.conditions import load_conditions
    from aqua_sim.dataset import generate_dataset
    from aqua_sim.render import gl

    gl.limit_render_threads(1)  # as a dataset worker (Mesa's llvmpipe only; no effect on a GPU)
    conditions = load_conditions()
    condition = conditions[args.condition]
    print(f"\n## rendering ({gl_renderer()})")
    with memory.sampling():
        ms = measure(condition, args.size, args.render_frames, args.repeats)
    print(f"one renderer, {condition.id}, {args.size[0]}x{args.size[1]}, "
          f"{args.render_frames} frames x {args.repeats}: GL alone {1e3 / ms['gl']:.0f} frames/s, "
          f"render-only {1e3 / ms['total']:.0f} frames/s (GL {ms['gl']:.2f}, box {ms['box']:.2f}, "
          f"optics {ms['optics']:.2f} ms/frame); card memory peak {memory.text()}")  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="gpu_check_") as tmp, memory.sampling():
        report = generate_dataset(
            os.path.join(tmp, "data"),
            gestures=args.gestures,
            conditions=args.conditions,
            size=args.size,
            workers=args.render_workers,
            max_duration_s=args.max_duration_s,
            progress=False,
        )
    if not report.ok:
        print(f"end to end: FAILED\n{report.summary()}")
        return
    print(f"end to end: {report.made} clip(s), {report.frames} frames in {report.wall_s:.1f} s "
          f"with {report.workers} workers: {report.frames / report.wall_s:.0f} frames/s; "
          f"card memory peak {memory.text()}")  # fmt: skip


def _sync(device) -> None:
    import torch

    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _training_step_s(model, config, args, device, amp) -> float:
    """Median seconds of one training step as `aqua-sim train` runs it (AMP on CUDA, a
    GradScaler for float16), on random clips of the input's shape."""
    import torch

    from aqua_sim.rrcommnet.epoch import train_one_epoch

    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda step: 1.0)
    scaler = torch.amp.GradScaler(device.type, enabled=amp == torch.float16)
    clips = torch.randn(args.batch, config.num_frames, 3, config.crop_px, config.crop_px)
    if device.type == "cuda":
        clips = clips.pin_memory()
    labels = torch.arange(args.batch) % 15
    times = []
    for _ in range(1 + args.repeats):  # the first is a warm-up: cuDNN picks its kernels
        t0 = time.perf_counter()
        train_one_epoch(
            model, [(clips, labels)], optimizer, scheduler, device=device, amp_dtype=amp,
            scaler=scaler, accum_steps=1, progress=False, epoch=1,
        )  # fmt: skip
        _sync(device)
        times.append(time.perf_counter() - t0)
    return statistics.median(times[1:])


def _inference_s(model, config, args, device, amp) -> float:
    """Median seconds of the 10-crop protocol on one chunk of ``config.window_frames`` frames
    at the working size of 320 x 256 video, as `aqua-sim evaluate` times a clip."""
    import torch

    from aqua_sim.rrcommnet import evaluate as reval
    from aqua_sim.rrcommnet.data import working_size

    w, h = working_size(*args.size, config.crop_px)
    frames = torch.randint(0, 256, (config.window_frames, h, w, 3), dtype=torch.uint8)
    classes = [f"m{i}" for i in range(config.num_classes)]
    times = []
    for _ in range(1 + args.repeats):
        _, seconds, windows = reval.predict_frames(
            model, frames, classes=classes, device=device, amp_dtype=amp
        )
        assert windows == 1, f"{windows} windows: the chunk should be one"
        times.append(seconds)
    return statistics.median(times[1:])


def model_check(name: str, args, device, memory: CardMemory) -> None:
    import torch

    from aqua_sim.rrcommnet import runtime
    from aqua_sim.rrcommnet.model import build_rrcommnet, get_config

    overrides = {"num_frames": args.frames, "crop_px": args.crop_px} if args.tiny else {}
    if args.tiny and name == "rrcommnet-skip":
        overrides["num_frames"] = args.frames // 2  # the same window, every other frame
    config = get_config(name, num_classes=15, **overrides)
    amp = runtime.autocast_dtype(device, cpu_bf16=False)
    cuda = device.type == "cuda"
    torch.manual_seed(0)
    with memory.sampling():
        if cuda:
            torch.cuda.reset_peak_memory_stats(device)
        model = build_rrcommnet(config=config)
        # channels-last as the trainer runs it; as evaluate runs it, only on a CPU
        model = runtime.prepare_model(model, device, channels_last=True)
        step_s = _training_step_s(model, config, args, device, amp)
        train_peak = torch.cuda.max_memory_allocated(device) if cuda else None
        if cuda:  # evaluate keeps CUDA models in the default layout
            model = model.to(memory_format=torch.contiguous_format)
        model = runtime.prepare_model(model.eval(), device, channels_last=not cuda)
        if cuda:
            torch.cuda.empty_cache()
            torch.cuda.reset_peak_memory_stats(device)
        infer_s = _inference_s(model, config, args, device, amp)
        infer_peak = torch.cuda.max_memory_allocated(device) if cuda else None
    precision = str(amp or torch.float32).removeprefix("torch.")
    peaks = (
        f"; torch peak {_gib(train_peak)} training, {_gib(infer_peak)} inference" if cuda else ""
    )
    print(f"{name}: {config.num_frames} frames (a {config.window_frames}-frame chunk) at "
          f"{config.crop_px} px, {precision}: training step (batch {args.batch}) {step_s:.3f} s, "
          f"10-crop inference of one chunk {infer_s:.3f} s{peaks}; card memory peak "
          f"{memory.text()}")  # fmt: skip
    del model
    if cuda:
        torch.cuda.empty_cache()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tiny", action="store_true", help="a size a CPU runs quickly (a dry run)")
    p.add_argument("--device", default="auto", help="auto (CUDA when present), cuda:N or cpu")
    p.add_argument("--batch", type=int, help="training batch (default 8; 2 with --tiny)")
    p.add_argument("--repeats", type=int, help="timed runs per figure (default 3; 1 with --tiny)")
    p.add_argument("--render-workers", type=int, help="generate workers (default: the cores, <= 8)")
    p.add_argument("--skip-render", action="store_true", help="models only")
    args = p.parse_args(argv)

    import torch

    from aqua_sim.rrcommnet import runtime

    device = runtime.pick_device(args.device)
    if device.type != "cuda" and not args.tiny:
        print(f"no CUDA device ({'torch ' + torch.__version__}): this check is for a GPU; "
              "run it with --tiny to try the script on a CPU", file=sys.stderr)  # fmt: skip
        return 2
    args.size = (320, 256)
    args.condition = "pool_training_tank"
    if args.tiny:
        args.batch = args.batch or 2
        args.repeats = args.repeats or 1
        args.frames, args.crop_px = 8, 48
        args.size, args.render_frames = (160, 128), 8
        args.gestures, args.conditions, args.max_duration_s = ["yes"], [args.condition], 0.5
    else:
        args.batch = args.batch or 8
        args.repeats = args.repeats or 3
        args.render_frames = 150
        args.gestures = ["battery_low", "stop", "danger"]
        args.conditions = [
            args.condition,
            "ocean_kelp_forest",
            "lake_quarry_clear",
            "reef_open_blue",
        ]
        args.max_duration_s = None
    args.render_workers = args.render_workers or min(8, os.cpu_count() or 1)
    torch.backends.cudnn.benchmark = True
    memory = CardMemory(device.index or 0)
    t0 = time.perf_counter()
    print("# gpu_check" + (" --tiny (figures of a dry run, not of a GPU)" if args.tiny else ""))
    machine(device)
    if not args.skip_render:
        rendering(args, memory)
    print(f"\n## models (batch {args.batch}, medians of {args.repeats} after a warm-up)")
    for name in MODELS:
        model_check(name, args, device, memory)
    print(f"\n# done in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
