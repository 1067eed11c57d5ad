"""Prints the figures of one row of RESULTS.md's run tables for each evaluate report named.

    .venv/bin/python docs/results/table_row.py docs/results/big-f16-e110-seed1 --data data-big

Reads the report's metrics.json (every test clip's probabilities) and, for the camera-distance
thirds, the dataset's ground truth. The water groups are those of RESULTS.md: the default test
waters (the conditions in environments/, not sampled), the first five sampled test waters
(`random_004` ... `random_024`) and the other sampled ones. No model is run.
"""

import argparse
import json
from pathlib import Path

import numpy as np


def mean_camera_distance_m(data: Path, rel_path: str) -> float:
    """Mean distance from the camera to the robot over a clip, from its ground truth (metres)."""
    truth = np.load(data / "ground_truth" / (Path(rel_path).stem + ".npz"))
    return float(np.linalg.norm(truth["camera_pos"] - truth["pos"], axis=1).mean())


def row(report: Path, data: Path) -> str:
    """The table figures of one report as a line of text."""
    summary = json.loads((report / "metrics.json").read_text())
    classes = summary["classes"]
    clips = summary["clips"]
    sampled = sorted({c["condition"] for c in clips if c["condition"].startswith("random_")})
    first_sampled = set(sampled[:5])

    def right(group):
        return sum(c["predicted"] == c["label_id"] for c in group)

    def true_prob(group):
        return float(np.mean([c["probabilities"][c["label_id"]] for c in group]))

    default = [c for c in clips if not c["condition"].startswith("random_")]
    first = [c for c in clips if c["condition"] in first_sampled]
    other = [c for c in clips if c["condition"] in set(sampled[5:])]
    top3 = np.mean([c["label_id"] in np.argsort(c["probabilities"])[-3:] for c in clips])
    ascend, surfacing = classes.index("ASCEND"), classes.index("EMERGENCY_SURFACING")
    swapped = sum(
        (c["label_id"], c["predicted"]) in ((ascend, surfacing), (surfacing, ascend)) for c in clips
    )
    by_distance = sorted(clips, key=lambda c: mean_camera_distance_m(data, c["rel_path"]))
    third = len(by_distance) // 3
    thirds = [right(by_distance[i * third : (i + 1) * third]) for i in range(3)]

    def share(group):
        return f"{100 * right(group) / len(group):.2f} % ({right(group)} of {len(group)})"

    return (
        f"{report.name}: default {share(default)} | all {share(clips)} | rec. prob. "
        f"{true_prob(default):.3f} / {true_prob(clips):.3f} | top-3 {100 * top3:.1f} % | "
        f"first 5 sampled {share(first)} | other sampled {share(other)} | "
        f"ASCEND <-> EMERGENCY_SURFACING {swapped} | near / middle / far thirds "
        f"{' / '.join(map(str, thirds))}"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+", type=Path, help="report folders with metrics.json")
    parser.add_argument("--data", type=Path, default=Path("data-big"), help="the scored dataset")
    args = parser.parse_args()
    for report in args.reports:
        print(row(report, args.data))


if __name__ == "__main__":
    main()
