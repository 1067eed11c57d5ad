"""Scoring transcripts of conversations against their ground truth.

A transcript and a ground truth are lists of messages ``{"label", "segment": [start_s,
end_s]}`` in time order (a transcript's also carry ``confidence`` and ``emitted_s``). Three
measures:

- **Transcription accuracy**: the label sequences are aligned by edit distance (Levenshtein,
  unit costs); a true message is transcribed when the alignment pairs it with a transcribed
  message of the same label. Accuracy is transcribed messages over true messages, as the
  paper's human study scored people writing down the messages they saw (88.2 %).
- **Segment metrics**: the edit distance itself (substitutions + deletions + insertions, over
  the true messages: the word error rate of speech recognition) and ActivityNet's mean
  average precision at temporal IoU 0.5 (a transcribed message is a true positive when it
  overlaps an unclaimed true message of its label by IoU >= 0.5, taken by confidence).
- **Latency**: for each transcribed true message, the time from its end to the moment the
  transcript knew it (``emitted_s - end``; negative when the message was recognised before it
  was over).
"""

from __future__ import annotations

import numpy as np

MAP_TIOU = 0.5


def align(truth: list[str], said: list[str]) -> list[tuple[int | None, int | None]]:
    """An edit-distance alignment of two label sequences as (truth index, said index) pairs;
    None on one side is a deletion or an insertion. Of equally short alignments, the one that
    pairs messages as early as possible (a message said twice is credited to its first
    saying, which also makes the latency the first one's)."""
    n, m = len(truth), len(said)
    pairs = _align_from_end(truth[::-1], said[::-1])
    return [
        (None if i is None else n - 1 - i, None if j is None else m - 1 - j) for i, j in pairs[::-1]
    ]


def _align_from_end(truth: list[str], said: list[str]) -> list[tuple[int | None, int | None]]:
    """The alignment of fewest edits, and of those the most matches (two substitutions and a
    deletion plus an insertion both cost 2, but the second transcribes one message more);
    its backtrace prefers pairs, from the ends inwards."""
    n, m = len(truth), len(said)
    # cost[i][j] = (edits, -matches) of truth[:i] against said[:j], compared lexicographically
    cost = [[(i + j, 0) if not (i and j) else None for j in range(m + 1)] for i in range(n + 1)]

    def diagonal(i, j):
        edits, minus_hits = cost[i - 1][j - 1]
        same = truth[i - 1] == said[j - 1]
        return (edits + (not same), minus_hits - same)

    def skip(i, j):
        edits, minus_hits = cost[i][j]
        return (edits + 1, minus_hits)

    for i in range(1, n + 1):
        for j in range(1, m + 1):
            cost[i][j] = min(diagonal(i, j), skip(i - 1, j), skip(i, j - 1))
    pairs, i, j = [], n, m
    while i or j:
        if i and j and cost[i][j] == diagonal(i, j):
            pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif i and cost[i][j] == skip(i - 1, j):
            pairs.append((i - 1, None))
            i -= 1
        else:
            pairs.append((None, j - 1))
            j -= 1
    return pairs[::-1]


def temporal_iou(a, b) -> float:
    inter = max(0.0, min(a[1], b[1]) - max(a[0], b[0]))
    union = max(a[1], b[1]) - min(a[0], b[0])
    return inter / union if union > 0 else 0.0


def score_transcript(truth: list[dict], said: list[dict]) -> dict:
    """Alignment counts and latencies of one conversation."""
    t_labels, s_labels = [m["label"] for m in truth], [m["label"] for m in said]
    pairs = align(t_labels, s_labels)
    hits, subs, dels, ins, latencies = [], 0, 0, 0, []
    for i, j in pairs:
        if i is None:
            ins += 1
        elif j is None:
            dels += 1
        elif t_labels[i] == s_labels[j]:
            hits.append(i)
            if "emitted_s" in said[j]:
                latencies.append(float(said[j]["emitted_s"]) - float(truth[i]["segment"][1]))
        else:
            subs += 1
    return {
        "messages": len(truth),
        "transcribed": len(hits),
        "substitutions": subs,
        "deletions": dels,
        "insertions": ins,
        "edits": subs + dels + ins,
        "per_message": [(t_labels[i], i in hits) for i in range(len(truth))],
        "latencies_s": latencies,
        "truth": t_labels,
        "said": s_labels,
    }


def average_precision(
    truth: list[list[dict]], said: list[list[dict]], label: str, *, tiou: float = MAP_TIOU
) -> float | None:
    """ActivityNet-style AP of one label over conversations (lists aligned by index); None
    when no true message has the label."""
    true_count = sum(m["label"] == label for clip in truth for m in clip)
    if not true_count:
        return None
    found = [
        (float(m.get("confidence", 1.0)), k, m["segment"])
        for k, clip in enumerate(said)
        for m in clip
        if m["label"] == label
    ]
    found.sort(key=lambda f: -f[0])
    claimed: set[tuple[int, int]] = set()
    tp = np.zeros(len(found))
    for n, (_, k, segment) in enumerate(found):
        best, best_iou = None, tiou
        for i, m in enumerate(truth[k]):
            if m["label"] != label or (k, i) in claimed:
                continue
            iou = temporal_iou(segment, m["segment"])
            if iou >= best_iou:
                best, best_iou = i, iou
        if best is not None:
            claimed.add((k, best))
            tp[n] = 1
    if not len(found):
        return 0.0
    recall = np.cumsum(tp) / true_count
    precision = np.cumsum(tp) / np.arange(1, len(found) + 1)
    # ActivityNet's interpolated AP: precision made monotone, summed over recall steps.
    precision = np.maximum.accumulate(precision[::-1])[::-1]
    steps = np.diff(np.concatenate([[0.0], recall]))
    return float((precision * steps).sum())


def summarize_conversations(
    truth: list[list[dict]], said: list[list[dict]], *, names: list[str] | None = None
) -> dict:
    """Overall, per-message and per-clip figures of transcripts ``said`` against ``truth``."""
    scores = [score_transcript(t, s) for t, s in zip(truth, said, strict=True)]
    total = sum(s["messages"] for s in scores)
    per_message: dict[str, list[bool]] = {}
    for s in scores:
        for label, ok in s["per_message"]:
            per_message.setdefault(label, []).append(ok)
    labels = sorted(per_message)
    aps = {label: average_precision(truth, said, label) for label in labels}
    latencies = [x for s in scores for x in s["latencies_s"]]
    overall = {
        "conversations": len(scores),
        "messages": total,
        "transcription_accuracy": sum(s["transcribed"] for s in scores) / total if total else None,
        "edit_distance": sum(s["edits"] for s in scores) / total if total else None,
        "substitutions": sum(s["substitutions"] for s in scores),
        "deletions": sum(s["deletions"] for s in scores),
        "insertions": sum(s["insertions"] for s in scores),
        "exact_transcripts": sum(s["edits"] == 0 for s in scores),
        f"map_tiou_{MAP_TIOU}": float(np.mean([a for a in aps.values() if a is not None]))
        if aps
        else None,
        "latency_s_mean": float(np.mean(latencies)) if latencies else None,
        "latency_s_median": float(np.median(latencies)) if latencies else None,
    }
    return {
        "overall": overall,
        "per_message": {
            label: {
                "messages": len(per_message[label]),
                "transcription_accuracy": float(np.mean(per_message[label])),
                f"ap_tiou_{MAP_TIOU}": aps[label],
            }
            for label in labels
        },
        "clips": [
            {"clip": (names[k] if names else k)}
            | {
                key: s[key]
                for key in ("messages", "transcribed", "edits", "truth", "said", "latencies_s")
            }
            for k, s in enumerate(scores)
        ],
    }
