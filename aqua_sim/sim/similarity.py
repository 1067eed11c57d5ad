"""How alike two messages look to a listener: dynamic time warping on simulated trajectories.

A listener sees the speaker's attitude and how it moves, not its world position or heading. So
each frame of a trajectory becomes a feature vector, in the frame of the speaker's starting
heading (the listener's view does not depend on which way the speaker faced at the start):

- attitude: the body's forward (x) and up (z) axes, unit vectors, 6 numbers (no angle wraps,
  pitch +-90 deg is well defined);
- body-frame velocity over ``VELOCITY_SCALE_M_S`` and body rates over ``RATE_SCALE_RAD_S``,
  3 numbers each: a surge or a roll rate of that size counts as much as a quarter-turn-ish
  change of attitude (an axis moving by about 1.4).

The distance of two messages is the cost of the cheapest monotone alignment of their frames
(DTW, Euclidean cost per aligned pair) divided by the sum of their frame counts, so a long
message is not far from everything because it is long. Pure numpy; nothing here renders.

Rank correlation with a recognizer's confusions (``confusion_correlation``) asks whether the
messages the model mixes up are the ones that move alike: Spearman's rho between similarity
(minus the distance) and the pair's confusion rate, over the off-diagonal message pairs.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from aqua_sim.sim import rotations
from aqua_sim.sim.trajectory import Trajectory

VELOCITY_SCALE_M_S = 0.3  # about a gesture's surge or heave speed
RATE_SCALE_RAD_S = math.pi / 2  # a quarter turn per second
FEATURE_NAMES = (
    "forward_x forward_y forward_z up_x up_y up_z "
    "surge_vel sway_vel heave_vel roll_rate pitch_rate yaw_rate"
).split()


def listener_features(traj: Trajectory) -> np.ndarray:
    """Per-frame features ``[N, 12]`` of a trajectory as a listener sees it (module docstring)."""
    matrices = np.stack([rotations.to_matrix(q) for q in traj.quat])  # body -> world, [N, 3, 3]
    forward0 = matrices[0][:, 0]
    heading = math.atan2(forward0[1], forward0[0])
    c, s = math.cos(-heading), math.sin(-heading)
    unturn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> start heading
    axes = np.einsum("ij,njk->nik", unturn, matrices)
    body_vel = np.einsum("nji,nj->ni", matrices, traj.lin_vel_m_s)  # R^T v
    return np.concatenate(
        [
            axes[:, :, 0],
            axes[:, :, 2],
            body_vel / VELOCITY_SCALE_M_S,
            traj.body_rate_rad_s / RATE_SCALE_RAD_S,
        ],
        axis=1,
    )


def dtw_distance(a: np.ndarray, b: np.ndarray) -> float:
    """DTW of two feature sequences ``[n, d]`` and ``[m, d]``, normalised by ``n + m``.

    The classic recurrence D[i, j] = cost[i, j] + min(D[i-1, j], D[i, j-1], D[i-1, j-1]),
    computed one anti-diagonal at a time (every cell of a diagonal depends only on the two
    before it), so the Python loop runs n + m times, not n * m.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or not len(a) or not len(b):
        raise ValueError(
            f"dtw_distance needs [n, d] and [m, d] with n, m >= 1: {a.shape}, {b.shape}"
        )
    n, m = len(a), len(b)
    cost = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for diagonal in range(2, n + m + 1):  # i + j over the 1-based cells of acc
        i = np.arange(max(1, diagonal - m), min(n, diagonal - 1) + 1)
        j = diagonal - i
        best = np.minimum(np.minimum(acc[i - 1, j], acc[i, j - 1]), acc[i - 1, j - 1])
        acc[i, j] = cost[i - 1, j - 1] + best
    return float(acc[n, m] / (n + m))


def distance_matrix(features: list[np.ndarray]) -> np.ndarray:
    """Symmetric matrix of ``dtw_distance`` between every pair, zero on the diagonal."""
    k = len(features)
    matrix = np.zeros((k, k))
    for i, j in itertools.combinations(range(k), 2):
        matrix[i, j] = matrix[j, i] = dtw_distance(features[i], features[j])
    return matrix


def closest_pairs(matrix: np.ndarray, labels, *, count: int | None = None) -> list[dict]:
    """Message pairs, most alike first: ``{"a", "b", "distance"}``."""
    pairs = [
        {"a": labels[i], "b": labels[j], "distance": float(matrix[i, j])}
        for i, j in itertools.combinations(range(len(labels)), 2)
    ]
    pairs.sort(key=lambda p: (p["distance"], p["a"], p["b"]))
    return pairs if count is None else pairs[:count]


def nearest(candidate: np.ndarray, features: list[np.ndarray], labels) -> list[dict]:
    """Existing messages by distance to a candidate's features, nearest first."""
    found = [
        {"message": label, "distance": dtw_distance(candidate, f)}
        for label, f in zip(labels, features, strict=True)
    ]
    return sorted(found, key=lambda p: (p["distance"], p["message"]))


def rank(values: np.ndarray) -> np.ndarray:
    """Ranks from 1, ties sharing their mean rank (as Spearman's rho needs)."""
    values = np.asarray(values, float)
    order = np.argsort(values, kind="mergesort")
    ranks = np.empty(len(values))
    sorted_values = values[order]
    start = 0
    while start < len(values):
        stop = start
        while stop + 1 < len(values) and sorted_values[stop + 1] == sorted_values[start]:
            stop += 1
        ranks[order[start : stop + 1]] = 0.5 * (start + stop) + 1.0
        start = stop + 1
    return ranks


def spearman(x, y) -> float:
    """Spearman's rank correlation (Pearson's on tie-averaged ranks); NaN if either is constant."""
    rx, ry = rank(x), rank(y)
    rx, ry = rx - rx.mean(), ry - ry.mean()
    denominator = math.sqrt(float((rx**2).sum() * (ry**2).sum()))
    return float((rx * ry).sum() / denominator) if denominator else float("nan")


def spearman_test(x, y, *, permutations: int, seed: int) -> tuple[float, float | None]:
    """Spearman's rho and its one-sided permutation p-value (rho this large or larger when
    ``y`` is shuffled; ``permutations`` shuffles from ``seed``); None for an undefined rho."""
    rho = spearman(x, y)
    if math.isnan(rho) or permutations < 1:
        return rho, None
    rx, ry = rank(x), rank(y)
    rx, ry = rx - rx.mean(), ry - ry.mean()
    scale = math.sqrt(float((rx**2).sum() * (ry**2).sum()))
    shuffled = np.random.default_rng(seed).permuted(np.tile(ry, (permutations, 1)), axis=1)
    hits = int(((shuffled @ rx) / scale >= rho - 1e-12).sum())
    return rho, (hits + 1) / (permutations + 1)


def confusion_correlation(
    distances: np.ndarray,
    labels,
    confusion: np.ndarray,
    confusion_labels,
    *,
    permutations: int = 10000,
    seed: int = 0,
) -> dict:
    """Spearman's rho of similarity (minus distance) against confusion, over message pairs.

    A pair's confusion rate is the share of both messages' clips the model gave to the other
    one, ``(C[a, b] + C[b, a]) / (clips of a + clips of b)`` (rows true, columns predicted).
    Pairs are the off-diagonal pairs of the messages in both lists. The p-value is one-sided
    (rho this large or larger) from ``permutations`` random shuffles of the confusion rates,
    seeded by ``seed``. Also returns each pair's figures, most confused first.
    """
    confusion = np.asarray(confusion, float)
    where = {label: i for i, label in enumerate(confusion_labels)}
    shared = [label for label in labels if label in where]
    if len(shared) < 3:
        raise ValueError(
            f"only {len(shared)} messages are both simulated and in the confusion matrix "
            f"({', '.join(shared) or 'none'}): a rank correlation needs 3 or more"
        )
    index = {label: i for i, label in enumerate(labels)}
    rows = confusion.sum(1)
    pairs = []
    for a, b in itertools.combinations(shared, 2):
        ca, cb = where[a], where[b]
        clips = rows[ca] + rows[cb]
        rate = (confusion[ca, cb] + confusion[cb, ca]) / clips if clips else 0.0
        pairs.append(
            {
                "a": a,
                "b": b,
                "distance": float(distances[index[a], index[b]]),
                "confused_clips": int(confusion[ca, cb] + confusion[cb, ca]),
                "confusion_rate": float(rate),
            }
        )
    similarity = -np.array([p["distance"] for p in pairs])
    rates = np.array([p["confusion_rate"] for p in pairs])
    rho, p_value = spearman_test(similarity, rates, permutations=permutations, seed=seed)
    confused = rates > 0
    rho_confused = spearman(similarity[confused], rates[confused]) if confused.sum() >= 3 else None
    if rho_confused is not None and math.isnan(rho_confused):
        rho_confused = None
    pairs.sort(key=lambda p: (-p["confusion_rate"], p["distance"]))
    return {
        "spearman_rho": None if math.isnan(rho) else rho,
        "p_value_one_sided": p_value,
        # the same over the pairs the model confused at least once (None below 3 such pairs)
        "spearman_rho_confused_pairs": rho_confused,
        "permutations": permutations,
        "pairs": len(pairs),
        "confused_pairs": int((rates > 0).sum()),
        "messages": shared,
        "left_out": sorted(set(labels) ^ set(confusion_labels)),
        "by_pair": pairs,
    }
