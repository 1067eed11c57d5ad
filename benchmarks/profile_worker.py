"""Where one worker's time goes when it makes clips of the default dataset: cProfile fractions.

Runs the worker's own code (``ClipHandler``: renderer set-up, simulation, rendering, image
formation, encoding, the files' bytes) in this process, on one thread as a worker with a
sibling does (``LP_NUM_THREADS=1``), for a few clips of the default plan grouped by condition as
a worker gets them, and prints the share of the time per stage and the functions with the most
time of their own. Shares, not seconds, are the result: they hold under load, seconds do not.

Run: ``.venv/bin/python benchmarks/profile_worker.py [--conditions 3] [--per-condition 3]
[--size 320x256] [--top 25]``.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time

os.environ.setdefault("LP_NUM_THREADS", "1")


def sample_jobs(conditions: int, per_condition: int, seed: int):
    """``per_condition`` clips (different messages) in each of ``conditions`` conditions spread
    over the default plan, in the order a worker gets them (grouped by condition)."""
    from aqua_sim.dataset.plan import plan_jobs, resolve_inputs

    all_gestures, gestures, chosen = resolve_inputs(None, None, 0, seed)
    jobs = plan_jobs(gestures, chosen, instances=1, seed=seed, num_classes=len(all_gestures))
    by_condition: dict[str, list] = {}
    for job in jobs:
        by_condition.setdefault(job.condition_id, []).append(job)
    groups = list(by_condition.values())
    step = max(1, len(groups) // conditions)
    picked = []
    for i in range(conditions):
        group = groups[(i * step) % len(groups)]
        picked += [group[(i + 5 * k) % len(group)] for k in range(per_condition)]
    return all_gestures, {c.id: c for c in chosen}, picked


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--conditions", type=int, default=3, help="conditions (default 3)")
    parser.add_argument(
        "--per-condition", type=int, default=3, help="clips per condition (default 3)"
    )
    parser.add_argument("--size", default="320x256")
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))

    from aqua_sim.dataset.worker import ClipHandler, ClipSettings
    from aqua_sim.render import gl

    gl.ensure_backend()
    all_gestures, conditions, jobs = sample_jobs(args.conditions, args.per_condition, args.seed)
    handler = ClipHandler(ClipSettings(width, height, 30.0, (), None))
    stages: dict[str, float] = {}
    frames = 0
    profile = cProfile.Profile()
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    profile.enable()
    for job in jobs:
        payload = (job, all_gestures[job.gesture_id], conditions[job.condition_id], args.seed)
        out = handler(payload)
        frames += out["frames"]
        for k, v in out["timings_s"].items():
            stages[k] = stages.get(k, 0.0) + v
    profile.disable()
    wall = time.perf_counter() - t0
    handler.close()
    busy = sum(stages.values())
    print(
        f"{len(jobs)} clips ({', '.join(j.clip_id for j in jobs)}), {frames} frames at "
        f"{width}x{height}; load {load:.2f} before, {os.getloadavg()[0]:.2f} after; "
        f"{frames / wall:.1f} frames/s under the profiler"
    )
    print("share of the worker's time: " + ", ".join(
        f"{k} {100 * v / busy:.1f}%" for k, v in stages.items() if v > 0
    ))  # fmt: skip
    stats = pstats.Stats(profile)
    total = stats.total_tt
    rows = sorted(stats.stats.items(), key=lambda kv: kv[1][2], reverse=True)[: args.top]
    print(f"\nfunctions by own time (share of {total:.1f} s profiled):")
    for (filename, line, name), (_, calls, own, cumulative, _) in rows:
        where = f"{os.path.basename(filename)}:{line}" if line else filename
        print(
            f"  {100 * own / total:5.1f}% own {100 * cumulative / total:5.1f}% cum "
            f"{calls:8d}x  {name}  ({where})"
        )


if __name__ == "__main__":
    main()
