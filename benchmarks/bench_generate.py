"""End-to-end speed of dataset generation against rendering alone, 1 against 2 local workers,
and the local engine against Ray with 2 workers.

Renders a fixed workload (3 messages x one condition per family, full-length clips at the
default 320 x 256, 30 fps) and prints, as medians over ``--repeats`` runs, with the load
average before, during (per round) and after:

* end-to-end frames/s of ``generate_dataset`` with 2 workers (and with 1), wall clock from the
  call to its return: process start, renderer set-up, simulation, rendering, image formation,
  encoding, writing;
* the same with ``engine="ray"`` and 2 actors on a Ray instance on this machine (started once
  before the clock; its start-up time is printed apart), skipped when Ray is not installed;
* where the workers' time goes (simulation, rendering, image formation, encoding, writing);
* render-only frames/s of the same clips at the same settings, also in 2 spawned workers:
  trajectories are simulated beforehand and frames are dropped instead of encoded;
* the speed-up of 2 workers over 1, Ray over local, and the projected time of the default
  375-clip dataset.

Run alone (nothing else on the machine): ``.venv/bin/python benchmarks/bench_generate.py
[--repeats 3]``. A quick check that it runs: ``--repeats 1 --size 64x48 --messages battery_low
--max-duration-s 0.5``. Figures go to BENCHMARKS.md ("Rendering and dataset generation", "End to
end"), with the load.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

MESSAGES = ("battery_low", "stop", "danger")  # 132, 201 and 229 frames at the nominal tempo


class RenderOnly:
    """Worker handler: render a pre-simulated trajectory and drop the frames."""

    def __init__(self, size):
        self.size, self.renderer, self.condition = size, None, None

    def __call__(self, payload):
        from aqua_sim.dataset import clip_generators
        from aqua_sim.dataset.worker import make_renderer

        job, condition, traj = payload
        if self.condition != condition.id:
            self.close()
            self.renderer = make_renderer(
                condition, width=self.size[0], height=self.size[1], layers=(), seed=job.scene_seed
            )
            self.condition = condition.id
        _, render_rng = clip_generators(job.seed)
        optics_before = self.renderer.stage_seconds["optics"]
        t0 = time.perf_counter()
        frames = sum(1 for _ in self.renderer.render_clip(traj, rng=render_rng))
        optics = self.renderer.stage_seconds["optics"] - optics_before
        return frames, time.perf_counter() - t0, optics

    def close(self):
        if self.renderer is not None:
            self.renderer.close()
        self.renderer, self.condition = None, None


def workload(per_family: int, messages):
    from aqua_sim.conditions import load_conditions

    conditions = list(load_conditions().values())
    chosen = []
    for family in dict.fromkeys(c.family for c in conditions):
        chosen += [c.id for c in conditions if c.family == family][:per_family]
    return list(messages), chosen


def end_to_end(messages, conditions, workers, size, env=None, engine="local", max_duration_s=None):
    from aqua_sim.dataset import generate_dataset

    saved = {k: os.environ.get(k) for k in (env or {})}
    os.environ.update(env or {})
    try:
        with tempfile.TemporaryDirectory(prefix="bench_generate_") as out:
            t0 = time.perf_counter()
            report = generate_dataset(
                out,
                gestures=messages,
                conditions=conditions,
                workers=workers,
                size=size,
                engine=engine,
                max_duration_s=max_duration_s,
                progress=False,
            )
            wall = time.perf_counter() - t0
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    if not report.ok:
        sys.exit(f"generation failed:\n{report.summary()}")
    return report.frames / wall, report


def render_only(messages, conditions, workers, size, max_duration_s=None):
    import functools
    import math

    from aqua_sim.conditions import load_conditions
    from aqua_sim.dataset import clip_generators, plan_jobs
    from aqua_sim.dataset.pool import Task, run_tasks
    from aqua_sim.dataset.worker import truncate
    from aqua_sim.sim.gestures import load_gestures
    from aqua_sim.sim.simulate import simulate_gesture

    gestures, all_conditions = load_gestures(), load_conditions()
    chosen = [all_conditions[c] for c in conditions]
    jobs = plan_jobs(
        [gestures[m] for m in messages], chosen, instances=1, seed=0, num_classes=len(gestures)
    )
    tasks = []
    for job in jobs:  # the same trajectories generate makes, simulated before the clock starts
        condition = all_conditions[job.condition_id]
        sim_rng, _ = clip_generators(job.seed)
        traj = simulate_gesture(
            gestures[job.gesture_id],
            rng=sim_rng,
            water=condition.water,
            fps=30.0,
            start_pos_m=condition.start_pos_m,
        )
        if max_duration_s is not None:  # as generate cuts it
            traj = truncate(traj, max(1, math.floor(max_duration_s * 30.0 + 1e-9)))
        tasks.append(Task(job.clip_id, job.condition_id, (job, condition, traj)))
    env = {"LP_NUM_THREADS": "1"} if workers > 1 and "LP_NUM_THREADS" not in os.environ else {}
    t0 = time.perf_counter()
    frames, busy, formation = 0, 0.0, 0.0
    for result in run_tasks(
        tasks, handler_factory=functools.partial(RenderOnly, size), workers=workers, env=env
    ):
        if not result.ok:
            sys.exit(f"render-only failed: {result.error}\n{result.detail}")
        frames += result.value[0]
        busy += result.value[1]
        formation += result.value[2]
    wall = time.perf_counter() - t0
    return frames / wall, frames / busy, formation / busy


def start_ray():
    """A Ray instance on this machine, 2 CPUs, started before any clock (None without Ray)."""
    import logging

    try:
        import ray
    except ImportError:
        print("Ray is not installed (pip install 'aqua_sim[ray]'): no Ray runs")
        return None
    t0 = time.perf_counter()
    ray.init(
        num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING
    )
    print(f"Ray started in {time.perf_counter() - t0:.1f} s (not in the Ray figures)")
    return ray


def dataset_frames() -> int:
    """Frames of the default dataset (every message in every condition, nominal tempo)."""
    from aqua_sim.conditions import load_conditions
    from aqua_sim.sim.gestures import load_gestures

    per_condition = sum(round(g.duration_s * 30.0) for g in load_gestures().values())
    return per_condition * len(load_conditions())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--per-family",
        type=int,
        default=1,
        help="conditions per family in the workload (default 1)",
    )
    parser.add_argument("--size", default="320x256")
    parser.add_argument(
        "--messages",
        default=",".join(MESSAGES),
        help=f"comma-separated message ids (default {','.join(MESSAGES)})",
    )
    parser.add_argument(
        "--max-duration-s",
        type=float,
        default=None,
        help="cut every clip to its first seconds (for a quick check that the script runs)",
    )
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray runs")
    args = parser.parse_args()
    cut = args.max_duration_s
    ray = None if args.no_ray else start_ray()
    size = tuple(int(v) for v in args.size.split("x"))
    messages, conditions = workload(args.per_family, args.messages.split(","))
    print(
        f"workload: {len(messages)} messages x {len(conditions)} conditions "
        f"({', '.join(conditions)}), {size[0]}x{size[1]} at 30 fps; "
        f"load before: {os.getloadavg()[0]:.2f}"
    )
    runs = {
        "e2e_2": [],
        "e2e_1": [],
        "e2e_1_lp1": [],
        "ray_2": [],
        "render_2": [],
        "render_core": [],
        "optics_share": [],
    }
    stages: dict[str, float] = {}
    frames = 0
    for repeat in range(args.repeats):
        fps2, report = end_to_end(messages, conditions, 2, size, max_duration_s=cut)
        runs["e2e_2"].append(fps2)
        frames = report.frames
        for k, v in report.stage_s.items():
            stages[k] = stages.get(k, 0.0) + v
        runs["e2e_1"].append(end_to_end(messages, conditions, 1, size, max_duration_s=cut)[0])
        runs["e2e_1_lp1"].append(
            end_to_end(
                messages, conditions, 1, size, env={"LP_NUM_THREADS": "1"}, max_duration_s=cut
            )[0]
        )
        if ray is not None:
            runs["ray_2"].append(
                end_to_end(messages, conditions, 2, size, engine="ray", max_duration_s=cut)[0]
            )
        wall_fps, core_fps, optics_share = render_only(messages, conditions, 2, size, cut)
        runs["render_2"].append(wall_fps)
        runs["render_core"].append(core_fps)
        runs["optics_share"].append(optics_share)
        ray_part = f", Ray 2 workers {runs['ray_2'][-1]:.1f}" if runs["ray_2"] else ""
        print(
            f"  run {repeat + 1}: end-to-end 2 workers {fps2:.1f}, 1 worker "
            f"{runs['e2e_1'][-1]:.1f} (LP_NUM_THREADS=1: {runs['e2e_1_lp1'][-1]:.1f}){ray_part}, "
            f"render-only 2 workers {wall_fps:.1f} frames/s; load {os.getloadavg()[0]:.2f}"
        )
    if ray is not None:
        ray.shutdown()
    med = {k: statistics.median(v) for k, v in runs.items() if v}
    # Ratios within a round (the configurations of a round run back to back), then the median:
    # less exposed to other jobs' load moving between rounds than a ratio of medians.
    round_ratio = statistics.median(
        a / b for a, b in zip(runs["e2e_2"], runs["render_2"], strict=True)
    )
    round_speedup = statistics.median(
        a / b for a, b in zip(runs["e2e_2"], runs["e2e_1"], strict=True)
    )
    round_speedup_lp1 = statistics.median(
        a / b for a, b in zip(runs["e2e_2"], runs["e2e_1_lp1"], strict=True)
    )
    busy = sum(stages.values())
    total = dataset_frames()
    if runs["ray_2"]:
        round_ray = statistics.median(
            a / b for a, b in zip(runs["ray_2"], runs["e2e_2"], strict=True)
        )
    print(f"\nclips: {len(messages) * len(conditions)}, frames per run: {frames}")
    print(f"end-to-end, 2 workers:      {med['e2e_2']:7.1f} frames/s")
    print(
        f"end-to-end, 1 worker:       {med['e2e_1']:7.1f} frames/s "
        f"(with LP_NUM_THREADS=1: {med['e2e_1_lp1']:.1f})"
    )
    print(
        f"render-only, 2 workers:     {med['render_2']:7.1f} frames/s "
        f"(per busy worker: {med['render_core']:.1f})"
    )
    if runs["ray_2"]:
        print(
            f"end-to-end, Ray 2 workers:  {med['ray_2']:7.1f} frames/s "
            f"({round_ray:.2f}x local 2 workers, median of per-round ratios)"
        )
    print(f"end-to-end / render-only:   {100 * round_ratio:7.1f} % (median of per-round ratios)")
    print(
        f"2 workers / 1 worker:       {round_speedup:7.2f}x "
        f"(vs 1 worker with LP_NUM_THREADS=1: {round_speedup_lp1:.2f}x; per-round medians)"
    )
    print(
        "worker time, end-to-end with 2 workers: "
        + ", ".join(
            f"{k.replace('_', ' ')} {100 * v / busy:.1f}%" for k, v in stages.items() if busy
        )
    )
    print(
        f"image formation in the render-only runs: {100 * med['optics_share']:.0f}% of "
        "the renderer's time"
    )
    renderer = sum(stages.get(k, 0.0) for k in ("setup", "rendering", "image_formation"))
    print(
        f"end-to-end / render-only from worker time (setup + rendering + image formation over "
        f"all stages; robust to outside load): {100 * renderer / busy:.1f} %"
    )
    print(
        f"default dataset: {total} frames -> {total / med['e2e_2'] / 60:.1f} min projected "
        "at the 2-worker end-to-end rate"
    )
    print(f"load after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
