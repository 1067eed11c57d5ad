"""Small summaries of `aqua-sim evaluate` reports, and paired tests read from them.

    .venv/bin/python tools/results_summary.py make runs/NAME/eval_test/NAME --out docs/results
    .venv/bin/python tools/results_summary.py show docs/results/big-f16-e110-seed0.json
    .venv/bin/python tools/results_summary.py compare A.json B.json [A2.json B2.json ...]

A report's metrics.json holds every clip's 15 probabilities (about 230 kB for 300 clips); the
summary (a few kB) keeps what RESULTS.md's figures and tests need: the overall figures, the clips
right per water and per instance, and every clip the model got wrong with its answer. Clips are
named by their path in the dataset (`test/NN_CLASS/LABEL__water__II.mp4`), so `compare` finds
the clips only one model of a pair got right (each pair must be scored on the same clips) and
gives the exact McNemar p, pooled over several pairs as `aqua-sim compare` does. `--conditions`
and `--instances-from` keep only some waters or the instances from one on (e.g. the 600 new
clips of `data-test5`, instances 2-9). No model is run.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import re
import sys
from collections import defaultdict
from pathlib import Path

from aqua_sim.rrcommnet import evaluate as reval
from aqua_sim.rrcommnet.compare import mcnemar_exact_p

_CLIP = re.compile(r"__(?P<water>[^/]+?)__(?P<instance>\d+)\.mp4$")
Z_95 = 1.959964  # two-sided 95 % normal quantile


def clip_key(rel_path: str) -> tuple[str, int]:
    """(water, instance) of a clip path ``.../LABEL__water__II.mp4``."""
    match = _CLIP.search(rel_path)
    if match is None:
        raise ValueError(f"{rel_path}: not an aqua-sim clip path (LABEL__water__II.mp4)")
    return match["water"], int(match["instance"])


def wilson_interval(right: int, clips: int) -> tuple[float, float]:
    """Wilson score interval of right / clips at 95 %."""
    share = right / clips
    centre = share + Z_95**2 / (2 * clips)
    half = Z_95 * math.sqrt(share * (1 - share) / clips + Z_95**2 / (4 * clips**2))
    scale = 1 + Z_95**2 / clips
    return (centre - half) / scale, (centre + half) / scale


def summarize(report_path: Path) -> dict:
    """The summary of one evaluate report (a metrics.json or its folder)."""
    report = reval.read_report(report_path)
    classes = report["classes"]
    clips = reval.report_predictions(report, source=report_path)
    counts: dict[str, list[int]] = defaultdict(lambda: [0, 0])  # "water__II": [right, clips]
    wrong = {}
    for c in clips:
        water, instance = clip_key(c.rel_path)
        ok = c.predicted == c.label_id
        counts[f"{water}__{instance:02d}"][0] += ok
        counts[f"{water}__{instance:02d}"][1] += 1
        if not ok:
            wrong[c.rel_path] = classes[c.predicted]
    paths = "\n".join(sorted(c.rel_path for c in clips))
    overall = report["overall"]
    return {
        "name": Path(report_path).name if Path(report_path).is_dir() else report_path.parent.name,
        "checkpoint": report.get("checkpoint"),
        "split": report.get("split"),
        "phases": report.get("phases"),
        "crops": report.get("crops"),
        "clips": len(clips),
        "right": len(clips) - len(wrong),
        "accuracy": overall["accuracy"],
        "recognition_probability": overall["recognition_probability"],
        "top3_accuracy": overall["top3_accuracy"],
        "clip_set_sha256": hashlib.sha256(paths.encode()).hexdigest(),
        "right_per_water_and_instance": dict(sorted(counts.items())),
        "wrong": dict(sorted(wrong.items())),
    }


def _keep(rel_path: str, conditions, instances_from: int) -> bool:
    water, instance = clip_key(rel_path)
    return (conditions is None or water in conditions) and instance >= instances_from


def _count(summary: dict, conditions, instances_from: int) -> tuple[int, int]:
    """(right, clips) of a summary, on the waters and instances kept."""
    right = clips = 0
    for key, (r, n) in summary["right_per_water_and_instance"].items():
        water, _, instance = key.rpartition("__")
        if (conditions is None or water in conditions) and int(instance) >= instances_from:
            right, clips = right + r, clips + n
    return right, clips


def show(summary: dict, conditions, instances_from: int) -> str:
    right, clips = _count(summary, conditions, instances_from)
    low, high = wilson_interval(right, clips)
    return (
        f"{summary['name']}: {right} of {clips} ({100 * right / clips:.2f} %, "
        f"Wilson 95 % {100 * low:.1f}-{100 * high:.1f} %)"
    )


def compare(pairs: list[tuple[dict, dict]], conditions, instances_from: int) -> list[str]:
    """Per pair and pooled: the clips only A / only B got right, and the exact McNemar p."""
    lines, only_a, only_b = [], 0, 0
    for a, b in pairs:
        if a["clip_set_sha256"] != b["clip_set_sha256"]:
            raise SystemExit(f"{a['name']} and {b['name']} were not scored on the same clips")
        wa = {p for p in a["wrong"] if _keep(p, conditions, instances_from)}
        wb = {p for p in b["wrong"] if _keep(p, conditions, instances_from)}
        oa, ob = len(wb - wa), len(wa - wb)
        only_a, only_b = only_a + oa, only_b + ob
        p = mcnemar_exact_p(oa, ob)
        lines.append(f"{a['name']} / {b['name']}: only A {oa}, only B {ob}, p = {p:.3g}")
    if len(pairs) > 1:
        p = mcnemar_exact_p(only_a, only_b)
        lines.append(f"pooled: only A {only_a}, only B {only_b}, exact McNemar p = {p:.3g}")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    make = sub.add_parser("make", help="write NAME.json for each report folder")
    make.add_argument("reports", nargs="+", type=Path)
    make.add_argument("--out", type=Path, required=True, help="folder for the summaries")
    for name in ("show", "compare"):
        p = sub.add_parser(name)
        p.add_argument("summaries", nargs="+", type=Path)
        p.add_argument("--conditions", help="comma-separated water ids to keep")
        p.add_argument("--instances-from", type=int, default=0, help="keep instances >= K")
    args = parser.parse_args(argv)
    if args.command == "make":
        args.out.mkdir(parents=True, exist_ok=True)
        for report in args.reports:
            summary = summarize(report)
            path = args.out / f"{summary['name']}.json"
            path.write_text(json.dumps(summary, indent=1) + "\n")
            print(f"{path}: {summary['right']} of {summary['clips']}")
        return 0
    summaries = [json.loads(p.read_text()) for p in args.summaries]
    conditions = set(args.conditions.split(",")) if args.conditions else None
    if args.command == "show":
        for s in summaries:
            print(show(s, conditions, args.instances_from))
        return 0
    if len(summaries) % 2:
        sys.exit("compare: give summaries in pairs, A B [A2 B2 ...]")
    pairs = list(zip(summaries[::2], summaries[1::2], strict=True))
    print("\n".join(compare(pairs, conditions, args.instances_from)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
