"""Paired comparison of two models scored on the same clips, from their saved reports.

Two accuracies on the same few hundred clips differ by chance more often than intuition says;
what matters is the clips on which the models disagree. ``compare_reports`` counts them (only A
right, only B right) overall, per message and per water, and gives the exact McNemar p-value:
the chance of a split of the disagreeing clips at least that uneven if each of them were a
fair coin toss between the two models. ``pool_comparisons`` sums the disagreeing clips of
several such pairs (two recipes, one pair per seed) into one test, since a single pair mixes the
recipes' difference with the seeds'.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from aqua_sim.rrcommnet.evaluate import read_matching_reports, report_names, report_predictions


def mcnemar_exact_p(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p for ``only_a`` clips right only under A, ``only_b`` only
    under B: twice the binomial(n, 1/2) tail at the smaller count, n = only_a + only_b."""
    if only_a < 0 or only_b < 0:
        raise ValueError(f"counts must be >= 0, got {only_a} and {only_b}")
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(only_a, only_b) + 1)) / 2**n
    return min(1.0, 2.0 * tail)


def _counts(pairs: list[tuple[bool, bool]]) -> dict:
    only_a = sum(a and not b for a, b in pairs)
    only_b = sum(b and not a for a, b in pairs)
    return {
        "clips": len(pairs),
        "correct_a": sum(a for a, _ in pairs),
        "correct_b": sum(b for _, b in pairs),
        "only_a": only_a,
        "only_b": only_b,
        "both": sum(a and b for a, b in pairs),
        "neither": sum(not a and not b for a, b in pairs),
        "mcnemar_p": mcnemar_exact_p(only_a, only_b),
    }


def compare_reports(
    path_a: str | Path, path_b: str | Path, *, conditions: Sequence[str] | None = None
) -> dict:
    """Clip-by-clip comparison of report A with report B (``metrics.json`` files or their
    folders), on all their clips or on those rendered in ``conditions`` (water ids)."""
    paths = [path_a, path_b]
    reports = read_matching_reports(paths, conditions=conditions)
    a, b = (report_predictions(r, source=p) for r, p in zip(reports, paths, strict=True))
    classes = reports[0]["classes"]
    right = [
        (pa.predicted == pa.label_id, pb.predicted == pb.label_id)
        for pa, pb in zip(a, b, strict=True)
    ]
    per_message = {
        name: _counts([r for r, p in zip(right, a, strict=True) if p.label_id == i])
        for i, name in enumerate(classes)
    }
    per_condition = {
        c: _counts([r for r, p in zip(right, a, strict=True) if p.condition == c])
        for c in sorted({p.condition for p in a})
    }
    name_a, name_b = report_names(paths)
    return {
        "a": name_a,
        "b": name_b,
        "reports": [str(p) for p in paths],
        "conditions": list(per_condition),
        "overall": _counts(right),
        "per_message": {k: v for k, v in per_message.items() if v["clips"]},
        "per_condition": per_condition,
    }


def pool_comparisons(results: Sequence[dict]) -> dict:
    """One exact McNemar test over several ``compare_reports`` results: their overall counts
    summed, so a test clip scored by three pairs of models counts three times, once a pair."""
    if not results:
        raise ValueError("pool_comparisons needs at least one comparison")
    counts = [k for k in results[0]["overall"] if k != "mcnemar_p"]  # the keys of _counts
    pooled = {k: sum(r["overall"][k] for r in results) for k in counts}
    pooled["mcnemar_p"] = mcnemar_exact_p(pooled["only_a"], pooled["only_b"])
    return pooled


def pooled_table(results: Sequence[dict], pooled: dict) -> str:
    """Markdown: one row per pair (A = its first report), then the pooled row."""
    lines = [
        f"{len(results)} pairs pooled: A got {pooled['only_a']} clips right that B missed, B "
        f"{pooled['only_b']} that A missed; exact McNemar p = {pooled['mcnemar_p']:.3g}",
        "",
        _head("pair (A / B)", "A", "B"),
    ]
    lines += [_row(f"{r['a']} / {r['b']}", r["overall"]) for r in results]
    lines.append(_row("pooled", pooled))
    return "\n".join(lines) + "\n"


def _head(label: str, a: str, b: str) -> str:
    """Markdown header of a count table: a first column ``label``, then A's and B's counts."""
    first = f"| {label} |" if label else "| |"
    return (
        f"{first} clips | {a} correct | {b} correct | only {a} | only {b} | McNemar p |\n"
        "|---|---:|---:|---:|---:|---:|---:|"
    )


def _row(label: str, c: dict) -> str:
    return (
        f"| {label} | {c['clips']} | {c['correct_a']} | {c['correct_b']} | {c['only_a']} | "
        f"{c['only_b']} | {c['mcnemar_p']:.3g} |"
    )


def comparison_table(result: dict) -> str:
    """Markdown: overall, then per message and per water, A's and B's correct clips, the clips
    only one of them got right, and the exact McNemar p of each row."""
    a, b, o = result["a"], result["b"], result["overall"]
    lines = [
        f"A = {a} ({result['reports'][0]}), B = {b} ({result['reports'][1]})",
        f"accuracy: A {100 * o['correct_a'] / o['clips']:.2f} %, "
        f"B {100 * o['correct_b'] / o['clips']:.2f} % on {o['clips']} clips; "
        f"they disagree on {o['only_a'] + o['only_b']} ({o['only_a']} only A got right, "
        f"{o['only_b']} only B); exact McNemar p = {o['mcnemar_p']:.3g}",
        "",
        "Per message (those on which they disagree):",
        "",
        _head("", a, b),
        _row("all", o),
    ]
    lines += [_row(m, c) for m, c in result["per_message"].items() if c["only_a"] + c["only_b"]]
    lines += ["", "Per water:", "", _head("water", a, b)]
    lines += [_row(w, c) for w, c in result["per_condition"].items()]
    return "\n".join(lines) + "\n"
