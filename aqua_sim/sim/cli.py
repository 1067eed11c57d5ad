"""``aqua-sim simulate``: fly gestures without rendering; report how well they hit their angles."""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate",
        help="fly gestures in the simulator (no rendering) and report angle and timing errors",
        description=(
            "Flies each gesture and prints, per gesture, the worst geodesic orientation error at "
            "a segment end, the duration against the paper's measured average, the accumulated "
            "rotation of multi-turn segments (and, with --json, the displacement). Exit code 1 "
            "if any segment misses its target attitude by more than --tolerance-deg or a "
            "multi-turn rotation by more than 5 %% (the misses are listed), unless "
            "--allow-infeasible; 2 for bad arguments or a gesture file that is refused."
        ),
    )
    p.add_argument(
        "gestures",
        nargs="*",
        metavar="MESSAGE",
        help="gesture ids (file stems in gestures/) or paths to gesture files (*.yaml); "
        "default: all",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="draw a varied instance from this seed (default: the nominal config)",
    )
    p.add_argument("--fps", type=float, default=30.0, help="trajectory sample rate (default 30)")
    p.add_argument(
        "--tolerance-deg",
        type=float,
        default=5.0,
        help="orientation error allowed at a segment end (default 5)",
    )
    p.add_argument(
        "--allow-infeasible",
        action="store_true",
        help="for experiments: fly gestures that ask for more than the autopilot's rate limits "
        "(a warning instead of a refusal) and exit 0 even when a segment misses its target",
    )
    p.add_argument(
        "--save",
        metavar="FILE.npz",
        default=None,
        help="save the trajectory of a single gesture as .npz (ground truth and qpos; "
        "'.npz' is appended when missing)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON line per gesture")
    p.set_defaults(handler=run)


def gesture_summary(gesture, traj, check) -> dict:
    """Worst segment-end error, duration error and multi-turn accumulation of one flight."""
    import numpy as np

    spins = []
    for r in traj.segments:
        for axis, (cmd, acc) in enumerate(
            zip(r.commanded_rotation_rad, r.accumulated_rotation_rad, strict=True)
        ):
            if abs(cmd) >= 2 * math.pi - 1e-9:
                spins.append(
                    {
                        "segment": r.index,
                        "axis": ("roll", "pitch", "yaw")[axis],
                        "commanded_deg": math.degrees(cmd),
                        "achieved_deg": math.degrees(acc),
                    }
                )
    paper = gesture.paper_duration_s
    return {
        "gesture": gesture.id,
        "worst_error_deg": check.worst_error_deg,
        "worst_segment": check.worst_segment,
        "duration_s": traj.duration_s,
        "nominal_duration_s": check.nominal_duration_s,
        "paper_duration_s": paper,
        "duration_error_pct": None if paper is None else 100.0 * (traj.duration_s - paper) / paper,
        "spins": spins,
        "displacement_m": (traj.pos_m[-1] - traj.pos_m[0]).tolist(),
        "finite": bool(np.isfinite(traj.qpos).all()),
        "flown_as_written": check.ok,
        "misses": [m.line() for m in check.misses],
    }


def _chosen_gestures(names: list[str], allow_infeasible: bool) -> list:
    """Gestures by id from gestures/, or by path to a file (for trying a new one)."""
    from aqua_sim.sim.gestures import load_gesture, load_gestures, resolve_gestures

    files = [n for n in names if n.endswith((".yaml", ".yml")) or Path(n).is_file()]
    ids = [n for n in names if n not in files]
    chosen = [load_gesture(n, allow_infeasible=allow_infeasible) for n in files]
    if ids or not files:
        chosen += resolve_gestures(ids, load_gestures(allow_infeasible=allow_infeasible))
    return chosen


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from aqua_sim.config import ConfigError
    from aqua_sim.sim.flight import check_flight
    from aqua_sim.sim.simulate import simulate_gesture

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            chosen = _chosen_gestures(args.gestures, args.allow_infeasible)
    except (ValueError, ConfigError) as exc:
        print(f"aqua-sim simulate: {exc}", file=sys.stderr)
        return 2
    for warning in caught:
        print(f"aqua-sim simulate: warning: {warning.message}", file=sys.stderr)
    if args.save and len(chosen) != 1:
        print("aqua-sim simulate: --save needs exactly one gesture", file=sys.stderr)
        return 2
    failed = False
    if not args.json:
        print(
            f"{'gesture':22s} {'worst err':>9s} {'duration':>8s} {'paper':>6s} {'d.err':>6s}"
            f"  spins (commanded -> achieved)"
        )
    for gesture in chosen:
        rng = None if args.seed is None else np.random.default_rng(args.seed)
        traj = simulate_gesture(gesture, rng=rng, vary=args.seed is not None, fps=args.fps)
        check = check_flight(gesture, traj, tolerance_deg=args.tolerance_deg)
        summary = gesture_summary(gesture, traj, check)
        failed |= not check.ok or not summary["finite"]
        if args.json:
            print(json.dumps(summary))
        else:
            spins = ", ".join(
                f"{s['axis']} {s['commanded_deg']:.0f} -> {s['achieved_deg']:.1f}"
                for s in summary["spins"]
            )
            paper, d_err = summary["paper_duration_s"], summary["duration_error_pct"]
            versus = "     -      -" if paper is None else f"{paper:6.2f} {d_err:+5.1f}%"
            print(
                f"{gesture.id:22s} {summary['worst_error_deg']:7.2f} deg {traj.duration_s:7.2f}s "
                f"{versus}  {spins}"
            )
            for miss in check.misses:
                print(f"  NOT FLOWN AS WRITTEN: {check.gesture_path}: {miss.line()}")
        if args.save:
            save_trajectory(args.save, traj)
    if failed and args.allow_infeasible:
        print("some segments missed their targets (exit 0: --allow-infeasible)", file=sys.stderr)
        return 0
    return 1 if failed else 0


def save_trajectory(path: str, traj) -> Path:
    """Write ``traj``'s ground truth and qpos to ``path`` (+ ``.npz``) whole or not at all."""
    import numpy as np

    from aqua_sim.io import atomic_open

    dest = Path(path if path.endswith(".npz") else f"{path}.npz")
    with atomic_open(dest, "wb") as f:
        np.savez_compressed(f, **traj.ground_truth(), qpos=traj.qpos)
    return dest
