"""Gesture similarity: DTW, listener features, rank correlation and ``aqua-sim similarity``."""

from __future__ import annotations

import itertools
import json

import matplotlib.image
import numpy as np
import pytest

from aqua_sim import GESTURES_DIR
from aqua_sim.cli import main
from aqua_sim.sim import similarity
from aqua_sim.sim.gestures import load_gestures
from aqua_sim.sim.simulate import simulate_gesture


def _dtw_by_recursion(a, b) -> float:
    n, m = len(a), len(b)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i, j in itertools.product(range(1, n + 1), range(1, m + 1)):
        step = min(acc[i - 1, j], acc[i, j - 1], acc[i - 1, j - 1])
        acc[i, j] = np.linalg.norm(a[i - 1] - b[j - 1]) + step
    return acc[n, m] / (n + m)


def test_dtw_by_hand_and_against_the_plain_recursion():
    # |a_i - b_j| for a = 0 1 2, b = 0 2: the best path 0-0, 1-0 (or 1-2), 2-2 costs 1; / 5.
    assert similarity.dtw_distance([[0.0], [1.0], [2.0]], [[0.0], [2.0]]) == pytest.approx(0.2)
    rng = np.random.default_rng(0)
    for n, m in ((1, 1), (1, 7), (9, 4), (13, 13)):
        a, b = rng.normal(size=(n, 3)), rng.normal(size=(m, 3))
        assert similarity.dtw_distance(a, b) == pytest.approx(_dtw_by_recursion(a, b))
        assert similarity.dtw_distance(a, b) == pytest.approx(similarity.dtw_distance(b, a))
    with pytest.raises(ValueError, match=r"\[n, d\]"):
        similarity.dtw_distance(np.zeros((3, 2)), np.zeros((3, 4)))


def test_a_slower_copy_is_closer_than_another_motion():
    t = np.linspace(0.0, 1.0, 40)[:, None]
    nod = np.sin(2 * np.pi * t)
    slow_nod = np.sin(2 * np.pi * np.linspace(0.0, 1.0, 60)[:, None])
    shake = np.cos(2 * np.pi * t)
    assert similarity.dtw_distance(nod, slow_nod) < 0.2 * similarity.dtw_distance(nod, shake)


def test_listener_features_do_not_depend_on_the_starting_heading():
    yes = load_gestures()["yes"]
    ahead = similarity.listener_features(simulate_gesture(yes, vary=False, fps=5))
    turned = similarity.listener_features(
        simulate_gesture(yes, vary=False, fps=5, start_yaw_rad=1.0)
    )
    assert ahead.shape == (len(ahead), len(similarity.FEATURE_NAMES))
    np.testing.assert_allclose(ahead, turned, atol=1e-6)
    assert np.abs(ahead[:, 6:]).max() > 0.1  # it moves


def test_spearman_with_ties_and_the_permutation_test():
    assert similarity.spearman([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert similarity.spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    np.testing.assert_array_equal(similarity.rank([5, 1, 5, 3]), [3.5, 1.0, 3.5, 2.0])
    # Pearson's r of the ranks [1, 2, 3, 4] and [1.5, 1.5, 3, 4] is 0.9486...
    assert similarity.spearman([1, 2, 3, 4], [0, 0, 1, 2]) == pytest.approx(0.9486833)
    rho, p = similarity.spearman_test(np.arange(30), np.arange(30) ** 2, permutations=999, seed=1)
    assert rho == pytest.approx(1.0) and p == pytest.approx(1 / 1000)
    rho, p = similarity.spearman_test([0, 1, 2], [5, 5, 5], permutations=99, seed=1)
    assert np.isnan(rho) and p is None


def test_confusion_follows_similarity():
    labels = ["A", "B", "C", "D"]
    distances = np.array([[0, 1, 2, 3], [1, 0, 4, 5], [2, 4, 0, 6], [3, 5, 6, 0]], dtype=float)
    # The closer the pair, the more clips confused; the report's class order differs.
    order = ["D", "C", "B", "A"]
    confusion = np.full((4, 4), 0)
    for (a, b), clips in zip(itertools.combinations(labels, 2), (6, 5, 4, 3, 2, 1), strict=True):
        confusion[order.index(a), order.index(b)] = clips
    np.fill_diagonal(confusion, 20)
    result = similarity.confusion_correlation(distances, labels, confusion, order)
    assert result["spearman_rho"] == pytest.approx(1.0)
    assert result["pairs"] == result["confused_pairs"] == 6
    assert (result["by_pair"][0]["a"], result["by_pair"][0]["b"]) == ("A", "B")
    with pytest.raises(ValueError, match="3 or more"):
        similarity.confusion_correlation(distances, labels, confusion[:2, :2], ["A", "X"])


def test_similarity_command(tmp_path, capsys):
    candidate = tmp_path / "nod_twice.yaml"
    text = (GESTURES_DIR / "yes.yaml").read_text().replace('name: "YES"', "name: NOD TWICE")
    candidate.write_text(text)
    labels = ["ASCEND", "EMERGENCY_SURFACING", "YES", "NO"]
    report = tmp_path / "eval" / "model" / "confusion.json"  # as `evaluate --out eval` writes it
    report.parent.mkdir(parents=True)
    matrix = [[8, 2, 0, 0], [3, 7, 0, 0], [0, 0, 10, 0], [0, 0, 1, 9]]
    report.write_text(json.dumps({"classes": labels, "matrix": matrix}))
    out = tmp_path / "sim"
    argv = ["similarity", "ascend", "emergency_surfacing", "yes", "no", "--fps", "5"]
    argv += [
        "--out",
        str(out),
        "--candidate",
        str(candidate),
        "--confusion",
        str(tmp_path / "eval"),
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "closest pairs" in printed and "NOD_TWICE" in printed and "Spearman rho" in printed
    result = json.loads((out / "similarity.json").read_text())
    assert result["messages"] == ["ASCEND", "EMERGENCY_SURFACING", "NO", "YES"]  # class order
    d = np.array(result["distance"])
    assert d.shape == (4, 4) and np.allclose(d, d.T) and np.all(np.diag(d) == 0)
    assert np.all(d[~np.eye(4, dtype=bool)] > 0)
    assert len(result["closest_pairs"]) == 6
    assert result["closest_pairs"][0]["distance"] == pytest.approx(d[d > 0].min(), abs=1e-6)
    nearest = result["candidate"]["nearest"]
    assert nearest[0]["message"] == "YES" and nearest[0]["distance"] < 1e-9  # the same motion
    assert result["confusion"]["pairs"] == 6 and result["confusion"]["confused_pairs"] == 2
    assert matplotlib.image.imread(out / "similarity.png").shape[2] in (3, 4)


def test_similarity_refuses_bad_input(tmp_path, capsys):
    assert main(["similarity", "no_such_message"]) == 2
    assert "no_such_message" in capsys.readouterr().err
    bad = tmp_path / "report.json"
    bad.write_text(json.dumps({"classes": ["A"], "something": 1}))
    assert main(["similarity", "yes", "no", "--confusion", str(bad), "--out", str(tmp_path)]) == 2
    assert "confusion_matrix" in capsys.readouterr().err
    # An `evaluate --out` folder of two models' reports: the command asks which one.
    reports = tmp_path / "eval"
    for name in ("a", "b"):
        (reports / name).mkdir(parents=True)
        (reports / name / "confusion.json").write_text(json.dumps({"classes": [], "matrix": []}))
    argv = ["similarity", "yes", "no", "--confusion", str(reports), "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "holds the reports of 2 models; name one" in capsys.readouterr().err
