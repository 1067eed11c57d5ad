"""Prints the figures of one row of RESULTS.md's run tables for each evaluate report named.

    .venv/bin/python tools/table_row.py runs/NAME/eval_test/NAME --data data-big

Reads the report's metrics.json (every test clip's probabilities) and, for the camera-distance
thirds, the dataset's ground truth. The water groups are those of RESULTS.md: the default test
waters (the conditions in environments/, not sampled), the first five sampled test waters
(`random_004` ... `random_024`) and the other sampled ones. No model is run.
"""

import argparse
from pathlib import Path

import numpy as np

from aqua_sim.rrcommnet import evaluate as reval


def mean_camera_distance_m(data: Path, rel_path: str) -> float:
    """Mean distance from the camera to the robot over a clip, from its ground truth (metres)."""
    truth = np.load(data / "ground_truth" / (Path(rel_path).stem + ".npz"))
    return float(np.linalg.norm(truth["camera_pos"] - truth["pos"], axis=1).mean())


def row(report_dir: Path, data: Path) -> str:
    """The table figures of one report as a line of text; the metrics are evaluate's own."""
    report = reval.read_report(report_dir)
    classes = report["classes"]
    clips = reval.report_predictions(report, source=report_dir)
    sampled = sorted({c.condition for c in clips if c.condition.startswith("random_")})
    groups = {
        "default": [c for c in clips if not c.condition.startswith("random_")],
        "all": clips,
        "first 5 sampled": [c for c in clips if c.condition in sampled[:5]],
        "other sampled": [c for c in clips if c.condition in sampled[5:]],
    }
    groups = {name: group for name, group in groups.items() if group}  # e.g. no sampled waters
    overall = {name: reval.summarize(group, classes)["overall"] for name, group in groups.items()}

    def right(group):
        return sum(c.predicted == c.label_id for c in group)

    def share(name):
        n = overall[name]["clips"]
        return f"{100 * overall[name]['accuracy']:.2f} % ({right(groups[name])} of {n})"

    confusion = report["confusion_matrix"]
    ascend, surfacing = classes.index("ASCEND"), classes.index("EMERGENCY_SURFACING")
    swapped = confusion[ascend][surfacing] + confusion[surfacing][ascend]
    by_distance = sorted(clips, key=lambda c: mean_camera_distance_m(data, c.rel_path))
    third = len(by_distance) // 3
    thirds = [right(by_distance[i * third : (i + 1) * third]) for i in range(3)]
    return (
        f"{report_dir.name}: "
        + " | ".join(f"{name} {share(name)}" for name in groups)
        + f" | rec. prob. {overall['default']['recognition_probability']:.3f} / "
        f"{overall['all']['recognition_probability']:.3f} | "
        f"top-3 {100 * overall['all']['top3_accuracy']:.1f} % | "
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
