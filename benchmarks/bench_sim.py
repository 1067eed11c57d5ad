"""Simulation speed: how fast each gesture is flown (no rendering), with and without added mass.

Prints, per gesture, the median wall time over --runs runs, the real-time factor, physics steps
per second and trajectory frames per second at 30 fps, plus the totals for one instance of every
message (one condition of the default dataset); then the same totals with the hull's added mass
off (``SimConfig.added_mass_scale = 0``), so the cost of the added-mass terms reads as the
difference in physics steps/s. Run alone: other load skews every figure.

    .venv/bin/python benchmarks/bench_sim.py --runs 5
    .venv/bin/python benchmarks/bench_sim.py --runs 1 --gestures ascend   # a quick check
"""

import argparse
import dataclasses
import os
import platform
import statistics
import time

from aqua_sim.sim.gestures import load_gestures
from aqua_sim.sim.simulate import load_sim_config, simulate_gesture


def _time_all(gestures, config, runs: int, fps: float, per_gesture: bool) -> tuple:
    total_wall, total_sim, total_frames, total_steps = 0.0, 0.0, 0, 0
    for g in gestures:
        simulate_gesture(g, vary=False, fps=fps, config=config)  # warm caches (meshes, model)
        walls = []
        for _ in range(runs):
            t0 = time.perf_counter()
            traj = simulate_gesture(g, vary=False, fps=fps, config=config)
            walls.append(time.perf_counter() - t0)
        wall = statistics.median(walls)
        steps = round(traj.duration_s / traj.info["clocks"]["physics_dt_s"])
        total_wall += wall
        total_sim += traj.duration_s
        total_frames += traj.num_frames
        total_steps += steps
        if per_gesture:
            print(
                f"{g.id:22s} {wall:7.3f} {traj.duration_s / wall:7.1f} {steps / wall:9.0f} "
                f"{traj.num_frames / wall:9.0f}"
            )
    return total_wall, total_sim, total_frames, total_steps


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--gestures", default="", help="comma-separated ids (default: all)")
    args = parser.parse_args()

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f} at start"
    )
    available = load_gestures()
    ids = [i for i in args.gestures.split(",") if i] or list(available)
    gestures = [available[i] for i in ids]
    with_added = load_sim_config()
    without = dataclasses.replace(with_added, added_mass_scale=0.0)
    print(f"{'gesture':22s} {'wall s':>7s} {'x real':>7s} {'steps/s':>9s} {'frames/s':>9s}")
    label = f"all {len(gestures)} (one condition)"
    for name, config, per_gesture in (
        ("with added mass", with_added, True),
        ("without added mass", without, False),
    ):
        wall, sim, frames, steps = _time_all(gestures, config, args.runs, args.fps, per_gesture)
        print(
            f"{label:22s} {wall:7.3f} {sim / wall:7.1f} {steps / wall:9.0f} "
            f"{frames / wall:9.0f}  {name}"
        )
    print(f"load average {os.getloadavg()[0]:.2f} at end")


if __name__ == "__main__":
    main()
