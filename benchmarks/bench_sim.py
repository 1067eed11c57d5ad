"""Simulation speed: how fast each gesture is flown (no rendering).

Prints, per gesture, the median wall time over --runs runs, the real-time factor, physics steps
per second and trajectory frames per second at 30 fps, plus the totals for one instance of every
message (one condition of the default dataset). Run alone: other load skews every figure.

    .venv/bin/python benchmarks/bench_sim.py --runs 5
"""

import argparse
import os
import platform
import statistics
import time

from aqua_sim.sim.gestures import load_gestures
from aqua_sim.sim.simulate import simulate_gesture


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--fps", type=float, default=30.0)
    args = parser.parse_args()

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f} at start"
    )
    gestures = load_gestures()
    total_wall, total_sim, total_frames, total_steps = 0.0, 0.0, 0, 0
    print(f"{'gesture':22s} {'wall s':>7s} {'x real':>7s} {'steps/s':>9s} {'frames/s':>9s}")
    for g in gestures.values():
        simulate_gesture(g, vary=False, fps=args.fps)  # warm caches (mesh volumes, model)
        walls = []
        for _ in range(args.runs):
            t0 = time.perf_counter()
            traj = simulate_gesture(g, vary=False, fps=args.fps)
            walls.append(time.perf_counter() - t0)
        wall = statistics.median(walls)
        clocks = traj.info["clocks"]
        steps = round(traj.duration_s / clocks["physics_dt_s"])
        total_wall += wall
        total_sim += traj.duration_s
        total_frames += traj.num_frames
        total_steps += steps
        print(
            f"{g.id:22s} {wall:7.3f} {traj.duration_s / wall:7.1f} {steps / wall:9.0f} "
            f"{traj.num_frames / wall:9.0f}"
        )
    print(
        f"{'all 15 (one condition)':22s} {total_wall:7.3f} {total_sim / total_wall:7.1f} "
        f"{total_steps / total_wall:9.0f} {total_frames / total_wall:9.0f}"
    )
    print(f"load average {os.getloadavg()[0]:.2f} at end")


if __name__ == "__main__":
    main()
