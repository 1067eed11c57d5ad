"""``aqua-sim similarity``: how alike the messages look to a listener, from their trajectories."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "similarity",
        help="distance between every pair of messages (DTW on simulated attitude and motion)",
        description="Fly every message once (nominal, still water, no rendering), turn each "
        "frame into what a listener sees (the body's forward and up axes in the speaker's "
        "starting heading, body-frame velocity and rates) and compare every pair by dynamic "
        "time warping. Writes similarity.json (the matrix, the pairs nearest first) and "
        "similarity.png (a heatmap) into --out and prints the closest pairs. --candidate "
        "reports a new message's nearest existing ones; --confusion sets the distances beside "
        "a recognizer's confusion matrix (Spearman's rank correlation).",
    )
    p.add_argument(
        "gestures", nargs="*", metavar="MESSAGE", help="gesture ids (gestures/*.yaml); default: all"
    )
    p.add_argument(
        "--fps",
        type=float,
        default=10.0,
        help="trajectory frames per second compared (default 10; the distance barely changes "
        "above that, the time grows with its square)",
    )
    p.add_argument("--out", default="similarity", help="output folder (default ./similarity)")
    p.add_argument("--top", type=int, default=10, help="closest pairs printed (default 10)")
    p.add_argument(
        "--candidate",
        metavar="FILE.yaml",
        help="a candidate new message (a gesture file): list its nearest existing messages",
    )
    p.add_argument(
        "--confusion",
        metavar="REPORT",
        help="an `aqua-sim evaluate` report (its metrics.json, confusion.json, their folder, or "
        "the --out folder of a one-model evaluate): rank correlation of similarity against the "
        "model's confusions",
    )
    p.set_defaults(handler=run)


def _read_confusion(path: str) -> tuple[list[str], list[list[int]], Path]:
    """Classes and confusion matrix (rows true, columns predicted) of an evaluate report."""
    path = Path(path)
    names = ("confusion.json", "metrics.json")
    if path.is_dir() and not any((path / n).is_file() for n in names):
        # The folder of `evaluate --out`: one report folder per checkpoint scored.
        models = sorted(d for d in path.iterdir() if (d / "confusion.json").is_file())
        if len(models) > 1:
            raise ValueError(
                f"--confusion {path} holds the reports of {len(models)} models; name one: "
                + ", ".join(str(d) for d in models)
            )
        path = models[0] if models else path
    if path.is_dir():
        path = next((path / n for n in names if (path / n).is_file()), path / "confusion.json")
    if not path.is_file():
        raise FileNotFoundError(
            f"--confusion {path}: not found (confusion.json or metrics.json of `aqua-sim evaluate`)"
        )
    try:
        report = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"--confusion {path}: not JSON ({exc})") from None
    matrix = (
        report.get("matrix", report.get("confusion_matrix")) if isinstance(report, dict) else None
    )
    classes = report.get("classes") if isinstance(report, dict) else None
    if not isinstance(classes, list) or not isinstance(matrix, list) or len(matrix) != len(classes):
        raise ValueError(
            f"--confusion {path}: no 'classes' with a square 'matrix' (confusion.json) or "
            f"'confusion_matrix' (metrics.json) of `aqua-sim evaluate`"
        )
    return classes, matrix, path


def _signed(value) -> str:
    return "- (no confusion to rank)" if value is None else f"{value:+.3f}"


def save_heatmap(matrix, labels, path: Path, *, title: str) -> None:
    """The distance matrix as a heatmap, small distances (look-alikes) dark, values written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from aqua_sim.io import atomic_open

    values = np.asarray(matrix)
    size = 2.0 + 0.45 * len(labels)
    fig, ax = plt.subplots(figsize=(size + 1.5, size))
    off = values[~np.eye(len(labels), dtype=bool)]
    image = ax.imshow(values, cmap="viridis", vmin=0.0, vmax=float(off.max()) if off.size else 1)
    ax.set_xticks(range(len(labels)), labels, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.set_title(title, fontsize=10)
    for i in range(len(labels)):
        for j in range(len(labels)):
            if i != j:
                ax.text(
                    j,
                    i,
                    f"{values[i, j]:.2f}",
                    ha="center",
                    va="center",
                    fontsize=6,
                    color="white" if values[i, j] < 0.5 * off.max() else "black",
                )
    fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="DTW distance (small: alike)")
    fig.tight_layout()
    with atomic_open(path, "wb") as f:
        fig.savefig(f, dpi=120, format="png")
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    from aqua_sim.config import ConfigError, check_fps
    from aqua_sim.io import write_json
    from aqua_sim.sim import similarity
    from aqua_sim.sim.gestures import load_gesture, load_gestures, resolve_gestures
    from aqua_sim.sim.simulate import simulate_gesture

    try:
        check_fps(args.fps)
        chosen = resolve_gestures(args.gestures, load_gestures())
        candidate = load_gesture(args.candidate) if args.candidate else None
        confusion = _read_confusion(args.confusion) if args.confusion else None
        if len(chosen) < 2 and candidate is None:
            raise ValueError("similarity needs two or more messages (or a --candidate)")
        if args.top < 0:
            raise ValueError(f"--top must not be negative, got {args.top}")
    except (ConfigError, OSError, ValueError) as exc:
        print(f"aqua-sim similarity: {exc}", file=sys.stderr)
        return 2

    labels, features = [], []
    for k, gesture in enumerate(chosen, 1):
        print(f"\rsimulating {k}/{len(chosen)} {gesture.id:<24}", end="", file=sys.stderr)
        traj = simulate_gesture(gesture, vary=False, fps=args.fps)
        labels.append(gesture.label)
        features.append(similarity.listener_features(traj))
    print("\rcomparing every pair" + " " * 30, file=sys.stderr)
    matrix = similarity.distance_matrix(features)
    pairs = similarity.closest_pairs(matrix, labels)
    result = {
        "method": "DTW on listener features, normalised by the frames of both",
        "features": list(similarity.FEATURE_NAMES),
        "velocity_scale_m_s": similarity.VELOCITY_SCALE_M_S,
        "rate_scale_rad_s": similarity.RATE_SCALE_RAD_S,
        "fps": args.fps,
        "messages": labels,
        "gestures": [g.id for g in chosen],
        "distance": matrix.round(6).tolist(),
        "closest_pairs": pairs,
    }
    if len(labels) >= 2:
        print(f"closest pairs (DTW distance, {args.fps:g} fps):")
        for pair in pairs[: args.top]:
            print(f"  {pair['distance']:.3f}  {pair['a']} ~ {pair['b']}")
    if candidate is not None:
        traj = simulate_gesture(candidate, vary=False, fps=args.fps)
        found = similarity.nearest(similarity.listener_features(traj), features, labels)
        result["candidate"] = {
            "file": str(args.candidate),
            "label": candidate.label,
            "nearest": found,
        }
        print(f"candidate {candidate.label} ({args.candidate}), nearest existing messages:")
        for entry in found[: max(args.top, 1)]:
            print(f"  {entry['distance']:.3f}  {entry['message']}")
    if confusion is not None:
        classes, counts, path = confusion
        try:
            corr = similarity.confusion_correlation(matrix, labels, counts, classes)
        except ValueError as exc:
            print(f"aqua-sim similarity: --confusion {path}: {exc}", file=sys.stderr)
            return 2
        result["confusion"] = {"report": str(path)} | corr
        p = corr["p_value_one_sided"]
        print(
            f"similarity vs confusion ({path}): Spearman rho {_signed(corr['spearman_rho'])} over "
            f"{corr['pairs']} message pairs (one-sided permutation p "
            f"{'-' if p is None else f'{p:.4f}'}); {corr['confused_pairs']} pairs confused"
        )
        for pair in [q for q in corr["by_pair"] if q["confused_clips"]][: args.top]:
            print(
                f"  {pair['a']} ~ {pair['b']}: {pair['confused_clips']} clips "
                f"({100 * pair['confusion_rate']:.1f}%), distance {pair['distance']:.3f}"
            )
    out = Path(args.out)
    write_json(out / "similarity.json", result)
    if len(labels) >= 2:
        save_heatmap(
            matrix,
            labels,
            out / "similarity.png",
            title=f"listener DTW distance, {len(labels)} messages",
        )
    print(f"wrote {out / 'similarity.json'}" + (" and similarity.png" if len(labels) >= 2 else ""))
    return 0
