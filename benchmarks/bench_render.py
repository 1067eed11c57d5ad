"""Render-only speed of the condition scenes at the dataset settings, and what image formation
and the quality settings cost.

    .venv/bin/python benchmarks/bench_render.py                 # all 25 conditions, 320 x 256
    .venv/bin/python benchmarks/bench_render.py --quality       # shadow / MSAA cost table
    .venv/bin/python benchmarks/bench_render.py --processes 2   # two renderers side by side

Each process is set up as a dataset worker is (``limit_render_threads(1)``: one llvmpipe and
one OpenCV thread). The trajectory (the "yes" gesture at 30 fps) is simulated before timing, so
figures are rendering only: "gl" is MuJoCo's render + RGB/depth read-back (with mj_forward),
"box" the robot's 2-D box, "optics" the underwater image formation. Every figure is the median
of ``--repeats`` runs over the same frames; the load average is printed alongside.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import statistics
import sys
import time

import numpy as np


def _uptime() -> str:
    try:
        return "load average " + " ".join(open("/proc/loadavg").read().split()[:3])
    except OSError:
        return "load average unknown"


def _setup():
    from aqua_sim.render import gl
    from aqua_sim.render import renderer as render

    gl.limit_render_threads(1)
    return render


def _trajectory(condition, frames: int):
    from aqua_sim.sim.gestures import load_gestures
    from aqua_sim.sim.simulate import simulate_gesture

    traj = simulate_gesture(
        load_gestures()["yes"], rng=np.random.default_rng(0), water=condition.water, fps=30.0,
        start_pos_m=condition.start_pos_m,
    )  # fmt: skip
    n = min(frames, traj.num_frames)
    cut = {
        f.name: getattr(traj, f.name)[:n]
        for f in dataclasses.fields(traj)
        if isinstance(getattr(traj, f.name), np.ndarray)
    }
    return dataclasses.replace(traj, **cut)


def measure(condition, size, frames: int, repeats: int, layers=frozenset()) -> dict:
    """Median per-frame milliseconds of each stage over ``repeats`` runs of ``frames`` frames."""
    render = _setup()
    traj = _trajectory(condition, frames)
    runs = []
    with render.ClipRenderer(
        condition, *size, scene_rng=np.random.default_rng(1), layers=frozenset(layers)
    ) as r:
        list(r.render_clip(_trajectory(condition, 3), np.random.default_rng(0)))  # warm-up
        for rep in range(repeats):
            for k in r.stage_seconds:
                r.stage_seconds[k] = 0.0
            t0 = time.perf_counter()
            for _ in r.render_clip(traj, np.random.default_rng(rep)):
                pass
            total = time.perf_counter() - t0
            runs.append({"total": total, **r.stage_seconds})
    n = traj.num_frames
    return {k: 1e3 * statistics.median(run[k] for run in runs) / n for k in runs[0]}


def _worker(args):
    condition_id, size, frames, repeats = args
    from aqua_sim.conditions import load_conditions

    return measure(load_conditions()[condition_id], size, frames, repeats)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--size", default="320x256", help="WIDTHxHEIGHT (default 320x256)")
    p.add_argument("--frames", type=int, default=90, help="frames per run (default 90)")
    p.add_argument("--repeats", type=int, default=3, help="runs per figure (default 3)")
    p.add_argument("--conditions", help="comma-separated condition ids (default: all)")
    p.add_argument("--quality", action="store_true", help="shadow / MSAA cost on one condition")
    p.add_argument("--processes", type=int, default=1, help="renderers running side by side")
    args = p.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))

    from aqua_sim.conditions import load_conditions

    conditions = load_conditions()
    ids = args.conditions.split(",") if args.conditions else list(conditions)
    print(f"# {args.size}, {args.frames} frames x {args.repeats} runs, LP_NUM_THREADS=1, "
          f"{os.cpu_count()} cores, {_uptime()}")  # fmt: skip

    if args.processes > 1:
        # Measured in spawned workers (this process never makes a GL context), alternating
        # "one alone" and "all side by side" rounds so that outside load hits both alike.
        ctx = multiprocessing.get_context("spawn")
        jobs = [(cid, size, args.frames, 1) for cid in ids]
        alone, side = [], []
        with ctx.Pool(1) as one, ctx.Pool(args.processes) as many:
            for _ in range(args.repeats):
                alone += [1e3 / m["total"] for m in one.map(_worker, jobs)]
                both = many.map(_worker, [job for job in jobs for _ in range(args.processes)])
                side += [args.processes * 1e3 / m["total"] for m in both]
        fps_alone, fps_side = statistics.median(alone), statistics.median(side)
        print(f"1 process: {fps_alone:.1f} frames/s; {args.processes} processes side by side: "
              f"{fps_side:.1f} frames/s in total ({fps_side / fps_alone:.2f}x); medians over "
              f"{len(jobs)} conditions x {args.repeats} rounds; {_uptime()}")  # fmt: skip
        return 0

    if args.quality:
        base = conditions[ids[0]]
        print(f"quality cost, condition {base.id}")
        print("| shadow map | MSAA | GL ms/frame | GL frames/s |")
        print("|---:|---:|---:|---:|")
        for shadow, msaa in ((0, 0), (1024, 0), (2048, 0), (0, 4), (2048, 4), (4096, 4)):
            c = dataclasses.replace(base, quality=dataclasses.replace(
                base.quality, shadow_size_px=shadow, msaa_samples=msaa
            ))  # fmt: skip
            ms = measure(c, size, args.frames, args.repeats)["gl"]
            print(f"| {shadow or 'off'} | {msaa or 'off'} | {ms:.2f} | {1e3 / ms:.0f} |")
        print(f"# {_uptime()}")
        return 0

    print("| condition | total ms/frame | gl | box | optics | render-only frames/s |")
    print("|---|---:|---:|---:|---:|---:|")
    rows = []
    for cid in ids:
        m = measure(conditions[cid], size, args.frames, args.repeats)
        rows.append(m)
        print(f"| {cid} | {m['total']:.2f} | {m['gl']:.2f} | {m['box']:.2f} | "
              f"{m['optics']:.2f} | {1e3 / m['total']:.0f} |")  # fmt: skip
        sys.stdout.flush()
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    print(f"| **median of {len(rows)}** | {med['total']:.2f} | {med['gl']:.2f} | "
          f"{med['box']:.2f} | {med['optics']:.2f} | {1e3 / med['total']:.0f} |")  # fmt: skip
    mask = measure(conditions[ids[0]], size, args.frames, args.repeats, layers={"mask"})
    print(f"# mask layer on {ids[0]}: +{mask['mask']:.2f} ms/frame; {_uptime()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
