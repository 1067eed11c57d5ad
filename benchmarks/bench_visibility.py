"""Does the listener see the speaker? The share of visible frames per water, for the shipped
waters and a fresh sample of random ones, with the distance rule on (and off, for comparison).

    .venv/bin/python benchmarks/bench_visibility.py                       # 50 sampled waters
    .venv/bin/python benchmarks/bench_visibility.py --shipped             # the 25 named ones
    .venv/bin/python benchmarks/bench_visibility.py --min-visibility 0    # the rule off

Each water gets one clip of a message (cycling through the 15), made by the dataset's own recipe
(``dataset.worker.render_clip``, the clip's seeds from ``--seed``) at ``--size``, and the share
of its frames in which the robot is visible (``render.visibility``) is printed with the
listener's distance. A clip whose robot is visible in fewer than ``--min-visibility`` of its
frames is the one ``generate`` would report as failed. This is a check, not a timing: it can
run beside other work. The sample is drawn with ``--sample-seed`` (not the dataset's default),
so it is fresh: the rule was not tuned on it.
"""

from __future__ import annotations

import argparse
import sys
import time


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--waters", type=int, default=50, help="sampled waters (default 50)")
    parser.add_argument("--shipped", action="store_true", help="the 25 named waters instead")
    parser.add_argument("--sample-seed", type=int, default=20261212)
    parser.add_argument("--seed", type=int, default=0, help="master seed of the clips")
    parser.add_argument("--size", default="128x96", help="frame size (default 128x96)")
    parser.add_argument("--fps", type=float, default=15.0)
    parser.add_argument("--min-visibility", type=float, default=0.95)
    parser.add_argument("--max-duration-s", type=float, default=None, help="cut every clip")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))

    import numpy as np

    from aqua_sim.conditions import load_conditions, sample_conditions
    from aqua_sim.dataset.plan import plan_jobs
    from aqua_sim.dataset.worker import make_renderer, render_clip
    from aqua_sim.render import gl
    from aqua_sim.render.visibility import RobotNotVisible
    from aqua_sim.sim.gestures import load_gestures

    gl.ensure_backend()
    gl.limit_render_threads(1)
    gestures = load_gestures()
    if args.shipped:
        waters = list(load_conditions().values())
    else:
        waters = sample_conditions(args.waters, np.random.default_rng(args.sample_seed))
    messages = list(gestures.values())
    print(
        f"{len(waters)} waters, one clip each at {width}x{height}, {args.fps:g} fps, "
        f"--min-visibility {args.min_visibility:g}"
    )
    print(
        f"{'water':24s} {'family':6s} {'jerlov':>6s} {'x turb':>6s} {'colour':7s} "
        f"{'message':20s} {'dist m':>6s} {'scale':>5s} {'visible':>7s}"
    )
    shares, failed = [], []
    start = time.perf_counter()
    for i, water in enumerate(waters):
        gesture = messages[i % len(messages)]
        jobs = plan_jobs([gesture], [water], instances=1, seed=args.seed, num_classes=len(gestures))
        job = jobs[0]
        renderer = make_renderer(water, width=width, height=height, layers=(), seed=job.scene_seed)
        try:
            out = render_clip(
                job, gesture, water, renderer, fps=args.fps,
                max_duration_s=args.max_duration_s, min_visibility=args.min_visibility,
            )  # fmt: skip
            share, distance, scale = (
                out.visible_frames,
                out.camera["distance_m"],
                out.camera["distance_scale"],
            )
        except RobotNotVisible as exc:
            path = renderer.last_path
            share = exc.visible_frames
            distance, scale = path.distance_m, path.distance_scale
            failed.append(water.id)
        finally:
            renderer.close()
        shares.append(share)
        v = water.visibility
        print(
            f"{water.id:24s} {water.family:6s} {v.jerlov_type:>6s} {v.turbidity_scale:6.2f} "
            f"{water.robot.colour:7s} {gesture.id:20s} {distance:6.2f} {scale:5.2f} "
            f"{share:7.1%}",
            flush=True,
        )
    shares = np.asarray(shares)
    print(
        f"visible frames: median {np.median(shares):.1%}, lowest {shares.min():.1%}; "
        f"{int((shares >= 0.95).sum())} of {len(shares)} clips at 95 % or more; "
        f"{len(failed)} short of --min-visibility {args.min_visibility:g}"
        + (f" ({', '.join(failed)})" if failed else "")
        + f"; {time.perf_counter() - start:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
