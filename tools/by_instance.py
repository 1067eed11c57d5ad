"""Accuracy of one evaluate report split by clip instance, with Wilson 95 % intervals.

    .venv/bin/python tools/by_instance.py runs/NAME/eval_test5/NAME --new-from 2
    .venv/bin/python tools/by_instance.py REPORT_A --new-from 2 --against REPORT_B

For a dataset rendered with `generate.py --instances K` (clip names end in `__NN.mp4`, NN the
instance): prints the clips right per instance, for the instances from --new-from on (those no
model had been scored on before), and for all, each per water too. With --against, also the
clips of those new instances only one of the two reports got right, and the exact McNemar p.
No model is run.
"""

import argparse
import math
import re
from collections import defaultdict
from pathlib import Path

from aqua_sim.rrcommnet import evaluate as reval
from aqua_sim.rrcommnet.compare import mcnemar_exact_p

INSTANCE = re.compile(r"__(\d+)\.mp4$")
Z_95 = 1.959964  # two-sided 95 % normal quantile


def wilson_interval(right: int, clips: int) -> tuple[float, float]:
    """Wilson score interval of a proportion right / clips, at 95 %."""
    share = right / clips
    centre = share + Z_95**2 / (2 * clips)
    half = Z_95 * math.sqrt(share * (1 - share) / clips + Z_95**2 / (4 * clips**2))
    scale = 1 + Z_95**2 / clips
    return (centre - half) / scale, (centre + half) / scale


def describe(name: str, clips) -> str:
    """'name: right of n (pct, interval lo-hi %)'."""
    right = sum(c.predicted == c.label_id for c in clips)
    low, high = wilson_interval(right, len(clips))
    return (
        f"{name}: {right} of {len(clips)} ({100 * right / len(clips):.2f} %, "
        f"95 % interval {100 * low:.1f}-{100 * high:.1f} %)"
    )


def instance_of(clip, source: Path) -> int:
    """The NN of a clip named `...__NN.mp4`."""
    match = INSTANCE.search(clip.rel_path)
    if match is None:
        raise SystemExit(f"{source}: clip {clip.rel_path} has no __NN instance suffix")
    return int(match.group(1))


def print_against(report: Path, other: Path, new_from: int) -> None:
    """Clips of instances >= new_from that only one report got right, and McNemar's p. The
    reports must hold the same clips, classes and split (``read_matching_reports``)."""
    paths = [report, other]
    try:
        reports = reval.read_matching_reports(paths)
    except ValueError as exc:
        raise SystemExit(str(exc)) from exc
    ours, theirs = (
        reval.report_predictions(r, source=p) for r, p in zip(reports, paths, strict=True)
    )
    pairs = [
        (a, b) for a, b in zip(ours, theirs, strict=True) if instance_of(a, report) >= new_from
    ]
    only_a = sum(a.predicted == a.label_id != b.predicted for a, b in pairs)
    only_b = sum(b.predicted == b.label_id != a.predicted for a, b in pairs)
    p_value = mcnemar_exact_p(only_a, only_b)
    print(
        f"instances {new_from}+, {len(pairs)} clips: only {report} right {only_a}, "
        f"only {other} right {only_b}, exact McNemar p = {p_value:.3g}"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path, help="report folder with metrics.json")
    parser.add_argument(
        "--new-from", type=int, default=2, help="first instance no model was scored on before"
    )
    parser.add_argument(
        "--against", type=Path, help="a second report on the same clips: McNemar on the new ones"
    )
    args = parser.parse_args()
    clips = reval.report_predictions(reval.read_report(args.report), source=args.report)
    by_instance = defaultdict(list)
    for clip in clips:
        by_instance[instance_of(clip, args.report)].append(clip)
    new = [c for i, group in by_instance.items() if i >= args.new_from for c in group]
    groups = {f"instance {i}": by_instance[i] for i in sorted(by_instance)}
    groups[f"instances {args.new_from}+"] = new
    groups["all"] = clips
    for name, group in groups.items():
        if group:
            print(describe(name, group))
    for name in (f"instances {args.new_from}+", "all"):
        for water in sorted({c.condition for c in groups[name]}):
            in_water = [c for c in groups[name] if c.condition == water]
            print("  " + describe(f"{name}, {water}", in_water))
    if args.against is not None:
        print_against(args.report, args.against, args.new_from)


if __name__ == "__main__":
    main()
