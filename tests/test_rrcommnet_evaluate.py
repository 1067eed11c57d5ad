"""The paper's test protocol, its metrics and report files, and ``aqua-sim evaluate | predict``."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import matplotlib.image
import numpy as np
import pytest
import torch
from helpers import (
    TINY_LABELS,
    copy_dataset,
    water_cast,
)

from aqua_sim.cli import main
from aqua_sim.rrcommnet import compare as reval_compare
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import evaluate as reval
from aqua_sim.rrcommnet.model import RRCommNet, get_config
from aqua_sim.rrcommnet.train import (
    load_checkpoint,
    model_from_checkpoint,
)

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]


@pytest.fixture(scope="module")
def checkpoint(tiny_checkpoint):
    """The session's rrcommnet-tiny checkpoint (conftest.py), trained 2 epochs on the tiny set."""
    return tiny_checkpoint


class LeftBrighter(torch.nn.Module):
    """A stand-in network: scores class 0 when the left half of a clip is brighter."""

    def __init__(self, num_classes: int):
        super().__init__()
        self.config = get_config("rrcommnet-tiny", num_classes=num_classes)

    def forward(self, clips):
        half = clips.shape[-1] // 2
        left = clips[..., :half].mean(dim=(1, 2, 3, 4))
        right = clips[..., half:].mean(dim=(1, 2, 3, 4))
        scores = torch.zeros(len(clips), self.config.num_classes)
        scores[:, 0] = 10.0 * (left > right).float()
        scores[:, 2] = 10.0 * (left <= right).float()
        return scores


def _left_bright_frames(n: int = 16) -> torch.Tensor:
    frames = np.zeros((n, 55, 55, 3), dtype=np.uint8)
    frames[:, :, :20] = 200
    return torch.from_numpy(frames)


def test_flipped_crops_credit_the_mirror_partner():
    model = LeftBrighter(3)
    # A left/right pair: the mirrored crops show a right-bright clip, which the partner map
    # turns back into evidence for class 0.
    probs, _, windows = reval.predict_frames(
        model, _left_bright_frames(), classes=["GO_LEFT", "YES", "GO_RIGHT"]
    )
    assert windows == 1 and probs.argmax() == 0 and probs[0] > 0.99
    # Without a pair (the paper's plain average), the 5 + 5 crops cancel out.
    probs, _, _ = reval.predict_frames(
        model, _left_bright_frames(), classes=["DANGER", "YES", "COLLECT_DATA"]
    )
    torch.testing.assert_close(probs[0], probs[2])
    # With the 5 unmirrored crops only, nothing cancels: the left-bright evidence stands.
    probs, _, _ = reval.predict_frames(
        model, _left_bright_frames(), classes=["DANGER", "YES", "COLLECT_DATA"], crops=5
    )
    assert probs.argmax() == 0 and probs[0] > 0.99


def _cli_trained_tiny(dataset_root, tmp_path, *flags):
    """A tiny model trained one epoch by ``aqua-sim train ... flags``, its class names, and the
    decoded frames (uint8, working size) of the first training clip."""
    rc = main(
        ["train", "--data", str(dataset_root), "--out", str(tmp_path / "r"),
         "--model", "rrcommnet-tiny", "--epochs", "1", "--batch", "3", "--val", "none",
         "--workers", "0", "--no-progress", *flags]
    )  # fmt: skip
    assert rc == 0
    model, classes = model_from_checkpoint(load_checkpoint(tmp_path / "r" / "last.pt"))
    record = rdata.open_dataset(dataset_root).split("train")[0]
    return model, classes, rdata.decode_all_frames(record.path, crop_px=model.config.crop_px)


def test_a_clip_normalised_model_scores_a_water_cast_alike(dataset_root, tmp_path):
    """Trained with --input-norm clip, the checkpoint says so and the 10-crop protocol uses it:
    a per-channel gain and offset of the whole clip leaves the probabilities as they were."""
    model, classes, frames = _cli_trained_tiny(dataset_root, tmp_path, "--input-norm", "clip")
    assert model.config.input_norm == "clip"
    frames = frames // 4
    cast = water_cast(frames)
    plain, _, _ = reval.predict_frames(model, torch.from_numpy(frames), classes=classes)
    tinted, _, _ = reval.predict_frames(model, torch.from_numpy(cast), classes=classes)
    torch.testing.assert_close(plain, tinted, atol=1e-4, rtol=1e-3)
    model.config = dataclasses.replace(model.config, input_norm="dataset")  # the paper's input
    tinted, _, _ = reval.predict_frames(model, torch.from_numpy(cast), classes=classes)
    assert not torch.allclose(plain, tinted, atol=1e-4, rtol=1e-3)


def test_a_whole_clip_model_scores_one_input_spread_over_the_clip(dataset_root, tmp_path):
    """Trained with --temporal-sampling whole, the checkpoint says so and the test protocol
    scores one input of the middle frames of equal segments, not consecutive windows."""
    model, classes, frames = _cli_trained_tiny(
        dataset_root, tmp_path, "--temporal-sampling", "whole"
    )
    assert model.config.temporal_sampling == "whole"
    frames = torch.from_numpy(frames)
    assert len(frames) == 30  # the 8 input frames are 1, 5, 9, ..., 28: frame 0 is not one
    changed = frames.clone()
    changed[0] = 255 - changed[0]
    whole, _, inputs = reval.predict_frames(model, frames, classes=classes)
    assert inputs == 1
    torch.testing.assert_close(reval.predict_frames(model, changed, classes=classes)[0], whole)
    # Two phases: frames at 1/4 and 3/4 of each 3.75-frame segment, so frame 0 is read.
    staggered, _, inputs = reval.predict_frames(model, frames, classes=classes, phases=2)
    assert inputs == 2
    assert not torch.allclose(
        reval.predict_frames(model, changed, classes=classes, phases=2)[0], staggered
    )
    model.config = dataclasses.replace(model.config, temporal_sampling="window")
    window, _, inputs = reval.predict_frames(model, frames, classes=classes)
    assert inputs == 2  # windows of 16 frames: 0-15 and the end-aligned 14-29
    assert not torch.allclose(reval.predict_frames(model, changed, classes=classes)[0], window)


def test_frames_sets_the_inputs_length_and_the_test_protocol_follows(dataset_root, tmp_path):
    """--frames N trains on N-frame inputs, the checkpoint keeps N, and the test protocol reads
    the middle frames of N equal segments: of 30 frames in 4 segments, frames 3, 11, 18, 26."""
    model, classes, frames = _cli_trained_tiny(
        dataset_root, tmp_path, "--temporal-sampling", "whole", "--frames", "4"
    )
    assert model.config.num_frames == 4
    frames = torch.from_numpy(frames)
    whole, _, inputs = reval.predict_frames(model, frames, classes=classes)
    assert inputs == 1
    unread = frames.clone()
    unread[[0, 5, 29]] = 255 - unread[[0, 5, 29]]
    torch.testing.assert_close(reval.predict_frames(model, unread, classes=classes)[0], whole)
    read = frames.clone()
    read[11] = 255 - read[11]
    assert not torch.allclose(reval.predict_frames(model, read, classes=classes)[0], whole)


def test_keep_time_stages_reaches_the_checkpoint_and_the_test_protocol(dataset_root, tmp_path):
    """--keep-time-stages 2 on the tiny variant's 8 frames leaves 4 feature steps, not 1; the
    model rebuilt from the checkpoint has them and scores a clip."""
    model, classes, frames = _cli_trained_tiny(dataset_root, tmp_path, "--keep-time-stages", "2")
    assert (model.config.keep_time_stages, model.config.feature_steps) == (2, 4)
    with torch.no_grad():
        steps = model.features(torch.zeros(1, 8, 3, 48, 48)).shape[1]
    assert steps == 4
    probs, _, _ = reval.predict_frames(model, torch.from_numpy(frames), classes=classes)
    assert probs.shape == (len(classes),) and torch.isclose(probs.sum(), torch.tensor(1.0))


def test_summary_metrics_by_hand():
    classes = ["A", "B", "C", "D"]
    p = [
        reval.ClipPrediction("a1", 0, (0.7, 0.2, 0.1, 0.0), 1.0, 2, "lake"),  # right
        reval.ClipPrediction("a2", 0, (0.2, 0.5, 0.3, 0.0), 3.0, 2, "pool"),  # wrong, 0 in top 3
        reval.ClipPrediction("b1", 1, (0.2, 0.05, 0.15, 0.6), 2.0, 1, "pool"),  # wrong, not top 3
    ]
    s = reval.summarize(p, classes)
    assert s["overall"]["accuracy"] == pytest.approx(1 / 3)
    assert s["overall"]["top3_accuracy"] == pytest.approx(2 / 3)
    assert s["overall"]["recognition_probability"] == pytest.approx((0.7 + 0.2 + 0.05) / 3)
    assert s["overall"]["inference_time_s"] == pytest.approx(2.0)
    assert s["per_message"]["A"]["accuracy"] == pytest.approx(0.5)
    assert s["per_message"]["A"]["recognition_probability"] == pytest.approx(0.45)
    assert s["per_message"]["C"]["clips"] == 0 and s["per_message"]["C"]["accuracy"] is None
    assert s["confusion_matrix"] == [[1, 1, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0], [0, 0, 0, 0]]
    table = reval.table_iii({"RRCommNet": s}).splitlines()
    assert table[0].startswith("| Message | RRCommNet accuracy (%) | RRCommNet probability")
    assert table[2] == "| A | 50.00 | 0.450 | 2.000 |"
    assert table[4] == "| C | - | - | - |"
    assert table[-1] == "| **Overall** | 33.33 | 0.317 | 2.000 |"
    assert s["per_condition"]["lake"]["accuracy"] == 1.0
    pool = s["per_condition"]["pool"]
    assert pool["clips"] == 2 and pool["accuracy"] == 0.0
    assert pool["recognition_probability"] == pytest.approx((0.2 + 0.05) / 2)
    assert pool["most_predicted"] == "B" and pool["most_predicted_clips"] == 1  # tie: first
    assert reval.condition_table(s).splitlines()[2:] == [
        "| lake | 1 | 100.00 | 0.700 | A (1 of 1) | - |",
        "| pool | 2 | 0.00 | 0.125 | B (1 of 2) | - |",
    ]
    assert reval.error_table(s).splitlines()[2:] == [
        "| a2 | pool | A | B | 0.200 | 0.500 |",
        "| b1 | pool | B | D | 0.050 | 0.600 |",
        "",
        "2 of 3 clips misclassified.",
    ]
    s["waters"] = {"lake": "lake, Jerlov 9C"}
    assert rdata.water_summary({}, "lake") == ""  # a dataset that does not record its waters
    lake = {"family": "lake", "visibility": {"jerlov_type": "9C"}, "robot": {"colour": "yellow"}}
    info = {"config": {"conditions": {"lake": lake}}}
    assert rdata.water_summary(info, "lake") == "lake, Jerlov 9C, yellow robot"
    info["config"]["robot_colour"] = "per-clip"  # the condition's colour is not what was drawn
    assert rdata.water_summary(info, "lake") == "lake, Jerlov 9C, robot colour per clip"
    assert reval.condition_table(s).splitlines()[2].endswith("| A (1 of 1) | lake, Jerlov 9C |")


def test_cli_evaluate_writes_the_report(checkpoint, dataset_root, tmp_path, capsys):
    out = tmp_path / "report"
    code = main(
        [
            "evaluate",
            "--checkpoint",
            str(checkpoint),
            "--data",
            str(dataset_root),
            "--split",
            "train",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0, capsys.readouterr().err
    name = checkpoint.parent.name
    metrics = json.loads((out / name / "metrics.json").read_text())
    clips = metrics["clips"]
    assert len(clips) == 6 and metrics["phases"] == 1 and metrics["crops"] == 10
    # The overall figures are those of the per-clip predictions.
    correct = [c["predicted"] == c["label_id"] for c in clips]
    assert metrics["overall"]["accuracy"] == pytest.approx(np.mean(correct))
    true_probs = [c["probabilities"][c["label_id"]] for c in clips]
    assert metrics["overall"]["recognition_probability"] == pytest.approx(np.mean(true_probs))
    for c in clips:
        assert sum(c["probabilities"]) == pytest.approx(1.0, abs=1e-4)
        assert c["windows"] == 2 and c["inference_time_s"] > 0  # 30 frames, 16-frame windows
    confusion = json.loads((out / name / "confusion.json").read_text())
    matrix = np.array(confusion["matrix"])
    num_classes = len(rdata.open_dataset(dataset_root).classes)  # 15, or more with added files
    assert matrix.shape == (num_classes, num_classes) and matrix.sum() == 6
    assert all(
        matrix[rdata.open_dataset(dataset_root).classes.index(lb)].sum() == 2 for lb in TINY_LABELS
    )
    conditions = {c.condition for c in rdata.open_dataset(dataset_root).split("train")}
    assert set(metrics["per_condition"]) == conditions
    assert sum(v["clips"] for v in metrics["per_condition"].values()) == 6
    assert len((out / name / "conditions.md").read_text().splitlines()) == 2 + len(conditions)
    info = rdata.open_dataset(dataset_root).info
    for condition in conditions:  # what the generator recorded of each water
        water = info["config"]["conditions"][condition]
        line = metrics["waters"][condition]
        assert line.startswith(water["family"]) and water["visibility"]["jerlov_type"] in line
        low, high = water["camera"]["distance_m"]
        assert (
            f"camera {low:.1f}-{high:.1f} m" in line
            and line in (out / name / "conditions.md").read_text()
        )
    errors = (out / name / "errors.md").read_text().splitlines()
    wrong = [c for c in metrics["clips"] if c["predicted"] != c["label_id"]]
    assert len(errors) == 2 + len(wrong) + 2  # header, rule, a row per error, blank, count
    assert errors[-1] == f"{len(wrong)} of 6 clips misclassified."
    for c in wrong:
        assert any(row.startswith(f"| {c['rel_path']} | {c['condition']} |") for row in errors)
    image = matplotlib.image.imread(out / name / "confusion.png")
    assert image.ndim == 3 and image.shape[0] > 300
    table = (out / "table.md").read_text().splitlines()
    assert len(table) == 2 + num_classes + 1  # header, rule, a row per message, overall
    assert table[-1].startswith("| **Overall** |")
    assert not list(out.rglob(".*.tmp"))  # every report file was renamed into place


def test_ensemble_averages_the_probabilities_by_hand():
    a = [
        reval.ClipPrediction("x", 0, (0.4, 0.6), 1.0, 1, "lake"),
        reval.ClipPrediction("y", 1, (0.9, 0.1), 2.0, 1, "lake"),
    ]
    b = [
        reval.ClipPrediction("x", 0, (0.9, 0.1), 0.5, 2, "lake"),
        reval.ClipPrediction("y", 1, (0.8, 0.2), 0.5, 2, "lake"),
    ]
    both = reval.ensemble([a, b])
    assert both[0].probabilities == pytest.approx((0.65, 0.35)) and both[0].predicted == 0
    assert both[1].probabilities == pytest.approx((0.85, 0.15)) and both[1].predicted == 0
    assert both[0].inference_time_s == pytest.approx(1.5) and both[0].windows == 3
    with pytest.raises(ValueError, match="different clips"):
        reval.ensemble([a, b[::-1]])
    with pytest.raises(ValueError, match="at least 2"):
        reval.ensemble([a])


def test_models_evaluated_together_equal_each_alone(checkpoint, dataset_root, monkeypatch):
    records = rdata.open_dataset(dataset_root).split("train")
    trained, classes = model_from_checkpoint(load_checkpoint(checkpoint))
    torch.manual_seed(1)
    other_size = RRCommNet(get_config("rrcommnet-tiny", num_classes=len(classes), crop_px=40))
    decoded = []
    real_decode = rdata.decode_frames

    def counting_decode(path, indices, *, crop_px):
        decoded.append(crop_px)
        return real_decode(path, indices, crop_px=crop_px)

    monkeypatch.setattr(rdata.clips, "decode_frames", counting_decode)
    models = [trained, other_size, trained]
    together = reval.evaluate_records(models, records, classes=classes, progress=False)
    # Each clip is decoded once per crop size, not once per model.
    assert sorted(decoded) == [40] * len(records) + [48] * len(records)
    for model, predictions in zip(models, together, strict=True):
        (alone,) = reval.evaluate_records([model], records, classes=classes, progress=False)
        assert [p.rel_path for p in predictions] == [r.rel_path for r in records]
        for a, b in zip(predictions, alone, strict=True):
            assert a.probabilities == pytest.approx(b.probabilities, abs=1e-6)
    assert together[0][0].probabilities != pytest.approx(together[1][0].probabilities)


def test_cli_evaluate_ensemble(checkpoint, dataset_root, tmp_path, capsys):
    args = ["evaluate", "--data", str(dataset_root), "--split", "train", "--no-progress"]
    args += ["--out", str(tmp_path / "r"), "--ensemble"]
    assert main(args + ["--checkpoint", str(checkpoint)]) == 2
    assert "--ensemble needs two or more --checkpoint" in capsys.readouterr().err
    assert main(args + ["--checkpoint", str(checkpoint)] * 2) == 0, capsys.readouterr().err
    name = f"{checkpoint.parent.name}-{checkpoint.stem}"  # one folder twice: named by file
    reports = {
        n: json.loads((tmp_path / "r" / n / "metrics.json").read_text())
        for n in (name, name + "+", "ensemble")
    }
    # A model averaged with itself is itself.
    for member, mean in zip(reports[name]["clips"], reports["ensemble"]["clips"], strict=True):
        assert mean["probabilities"] == pytest.approx(member["probabilities"])
    assert reports["ensemble"]["checkpoint"] == [str(checkpoint)] * 2
    assert "ensemble accuracy (%)" in (tmp_path / "r" / "table.md").read_text()


@pytest.fixture(scope="module")
def two_models_scored(checkpoint, dataset_root, tmp_path_factory):
    """`evaluate --ensemble` of the trained checkpoint and the same network with other weights:
    (the two checkpoints, the report folder)."""
    ckpt = load_checkpoint(checkpoint)
    torch.manual_seed(1)
    ckpt["model"] = RRCommNet(model_from_checkpoint(ckpt)[0].config).state_dict()
    other = tmp_path_factory.mktemp("other") / "other" / "last.pt"
    other.parent.mkdir()
    torch.save(ckpt, other)
    live = tmp_path_factory.mktemp("live")
    args = ["evaluate", "--data", str(dataset_root), "--split", "train", "--no-progress"]
    args += ["--checkpoint", str(checkpoint), "--checkpoint", str(other)]
    assert main(args + ["--ensemble", "--out", str(live)]) == 0
    return (checkpoint, other), live


def test_cli_ensemble_of_saved_reports_equals_evaluate_ensemble(
    two_models_scored, tmp_path, capsys
):
    (checkpoint, other), live = two_models_scored
    members = [live / checkpoint.parent.name / "metrics.json", live / "other"]  # file or folder
    assert main(["ensemble", *map(str, members), "--out", str(tmp_path / "saved")]) == 0
    assert "ensemble: accuracy" in capsys.readouterr().out
    expected = json.loads((live / "ensemble" / "metrics.json").read_text())
    saved = json.loads((tmp_path / "saved" / "ensemble" / "metrics.json").read_text())
    assert saved["overall"]["accuracy"] == expected["overall"]["accuracy"]
    assert saved["confusion_matrix"] == expected["confusion_matrix"]
    assert saved["checkpoint"] == expected["checkpoint"] == [str(checkpoint), str(other)]
    for a, b in zip(saved["clips"], expected["clips"], strict=True):
        assert a["rel_path"] == b["rel_path"] and a["probabilities"] == pytest.approx(
            b["probabilities"]
        )
    assert saved["clips"][0]["probabilities"] != pytest.approx(
        json.loads(members[0].read_text())["clips"][0]["probabilities"]
    )  # the members differ, so the average is neither of them
    table = (tmp_path / "saved" / "table.md").read_text()
    assert f"{checkpoint.parent.name} accuracy (%)" in table and "ensemble accuracy" in table
    assert (tmp_path / "saved" / "ensemble" / "errors.md").is_file()
    index = json.loads((tmp_path / "saved" / "summary.json").read_text())
    assert set(index) == {checkpoint.parent.name, "other", "ensemble"}
    assert index["ensemble"]["overall"] == saved["overall"] and index["ensemble"]["crops"] == 10

    # Reports that cannot be averaged are refused, naming the file.
    def refused(*paths) -> str:
        assert main(["ensemble", *map(str, paths), "--out", str(tmp_path / "bad")]) == 2
        return capsys.readouterr().err

    assert "at least 2 reports" in refused(members[0])
    assert f"report not found: {tmp_path / 'nowhere'}" in refused(members[0], tmp_path / "nowhere")
    report = json.loads(members[0].read_text())
    fewer = tmp_path / "fewer" / "metrics.json"
    fewer.parent.mkdir()
    fewer.write_text(json.dumps(report | {"clips": report["clips"][1:]}))
    assert f"{fewer}: scored 5 clips" in refused(members[0], fewer)
    renamed = tmp_path / "renamed.json"
    renamed.write_text(json.dumps(report | {"classes": ["X"] + report["classes"][1:]}))
    err = refused(members[0], renamed)
    assert f"{renamed}: its classes differ" in err and "X" in err
    assert f"{other}: not JSON" in refused(members[0], other)
    assert "not a metrics.json" in refused(members[0], live / "summary.json")


def test_mcnemar_exact_p_is_the_doubled_binomial_tail():
    assert reval_compare.mcnemar_exact_p(0, 0) == 1.0
    assert reval_compare.mcnemar_exact_p(0, 5) == pytest.approx(2 / 32)
    assert reval_compare.mcnemar_exact_p(6, 1) == pytest.approx(2 * (1 + 7) / 128)
    assert reval_compare.mcnemar_exact_p(3, 3) == 1.0  # an even split is capped at 1
    # 29 against 17 disagreeing clips: p = 0.104
    assert reval_compare.mcnemar_exact_p(29, 17) == pytest.approx(0.1038, abs=1e-4)
    with pytest.raises(ValueError, match="must be >= 0"):
        reval_compare.mcnemar_exact_p(-1, 2)


def test_cli_compare_counts_the_clips_each_report_got_right(two_models_scored, tmp_path, capsys):
    (checkpoint, _), live = two_models_scored
    a, b = live / checkpoint.parent.name, live / "other"
    capsys.readouterr()
    assert main(["compare", str(a), str(b), "--out", str(tmp_path / "cmp")]) == 0
    printed = capsys.readouterr().out
    result = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert (tmp_path / "cmp" / "compare.md").read_text() == printed
    right = [
        [
            c["predicted"] == c["label_id"]
            for c in json.loads((r / "metrics.json").read_text())["clips"]
        ]
        for r in (a, b)
    ]
    o = result["overall"]
    assert o["clips"] == len(right[0]) == o["both"] + o["neither"] + o["only_a"] + o["only_b"]
    assert o["correct_a"] == sum(right[0]) and o["correct_b"] == sum(right[1])
    assert o["only_a"] == sum(x and not y for x, y in zip(*right, strict=True))
    assert o["only_b"] == sum(y and not x for x, y in zip(*right, strict=True))
    assert o["mcnemar_p"] == reval_compare.mcnemar_exact_p(o["only_a"], o["only_b"])
    assert sum(c["clips"] for c in result["per_message"].values()) == o["clips"]
    assert sum(c["only_a"] for c in result["per_condition"].values()) == o["only_a"]
    assert (result["a"], result["b"]) == (checkpoint.parent.name, "other")
    assert f"{100 * sum(right[0]) / len(right[0]):.2f} %" in printed

    # A model compared with itself disagrees nowhere.
    assert main(["compare", str(a), str(a)]) == 0
    assert "they disagree on 0 " in capsys.readouterr().out

    # One water only; an unknown water or mismatched clips are refused, naming the file.
    water = sorted(result["per_condition"])[0]
    assert (
        main(["compare", str(a), str(b), "--conditions", water, "--out", str(tmp_path / "w")]) == 0
    )
    one = json.loads((tmp_path / "w" / "compare.json").read_text())
    assert one["overall"] == result["per_condition"][water] and one["conditions"] == [water]
    capsys.readouterr()
    assert main(["compare", str(a), str(b), "--conditions", "no_such_water"]) == 2
    err = capsys.readouterr().err
    assert f"no clip of {a} is in condition(s) no_such_water" in err and water in err
    report = json.loads((a / "metrics.json").read_text())
    fewer = tmp_path / "fewer.json"
    fewer.write_text(json.dumps(report | {"clips": report["clips"][1:]}))
    assert main(["compare", str(a), str(fewer)]) == 2
    assert f"{fewer}: scored {o['clips'] - 1} clips" in capsys.readouterr().err

    # A report of one water (a dataset of it alone) pairs with one of more waters on that water.
    clips = report["clips"]
    two_waters = tmp_path / "two_waters.json"
    two_waters.write_text(
        json.dumps(report | {"clips": [clips[0] | {"condition": "elsewhere"}] + clips[1:]})
    )
    only = tmp_path / "one_water.json"
    only.write_text(json.dumps(report | {"clips": clips[1:]}))
    assert main(["compare", str(only), str(two_waters)]) == 2
    assert f"{two_waters}: scored {len(clips)} clips" in capsys.readouterr().err
    args = ["compare", str(only), str(two_waters), "--conditions", water]
    assert main([*args, "--out", str(tmp_path / "o")]) == 0
    same = json.loads((tmp_path / "o" / "compare.json").read_text())["overall"]
    assert same["clips"] == len(clips) - 1 and same["only_a"] == same["only_b"] == 0

    # Several pairs pool their disagreeing clips: (A, B) and (B, A) cancel to an even split.
    assert o["only_a"] != o["only_b"]  # so that the pooled split below differs from A-B's
    pairs = [str(a), str(b), str(b), str(a)]
    assert main(["compare", *pairs, "--out", str(tmp_path / "pool")]) == 0
    printed = capsys.readouterr().out
    saved = json.loads((tmp_path / "pool" / "compare.json").read_text())
    assert saved["pairs"][0]["overall"] == o
    pooled = saved["pooled"]
    assert pooled["clips"] == 2 * o["clips"] and pooled["correct_a"] == pooled["correct_b"]
    assert pooled["only_a"] == pooled["only_b"] == o["only_a"] + o["only_b"]
    assert pooled["mcnemar_p"] == 1.0 and "2 pairs pooled" in printed
    assert main(["compare", str(a), str(a), str(a), str(b)]) == 0  # one pair agrees everywhere
    assert f"| pooled | {2 * o['clips']} | {2 * o['correct_a']} |" in capsys.readouterr().out
    assert main(["compare", str(a), str(b), str(a)]) == 2
    assert "compare takes reports in pairs" in capsys.readouterr().err


def test_cli_evaluate_refuses_other_classes(checkpoint, dataset_root, tmp_path, capsys):
    ckpt = torch.load(checkpoint, weights_only=True)
    ckpt["class_names"] = list(reversed(ckpt["class_names"]))
    other = tmp_path / "other.pt"
    torch.save(ckpt, other)
    code = main(
        [
            "evaluate",
            "--checkpoint",
            str(other),
            "--data",
            str(dataset_root),
            "--split",
            "train",
            "--out",
            str(tmp_path / "r"),
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert "classInd.txt" in err and "other.pt" in err and "differ" in err


def test_select_conditions_keeps_the_named_waters_in_order(dataset_root):
    records = rdata.open_dataset(dataset_root).split("train")
    waters = ["lake", "pool", "lake", "reef", "pool", "lake"]
    records = [dataclasses.replace(r, condition=w) for r, w in zip(records, waters, strict=True)]
    kept = rdata.select_conditions(records, ["pool", "lake"], source="m.jsonl")
    assert kept == [r for r in records if r.condition != "reef"]
    with pytest.raises(rdata.DatasetError, match=r"m\.jsonl.*sea.*lake, pool, reef"):
        rdata.select_conditions(records, ["lake", "sea"], source="m.jsonl")
    with pytest.raises(rdata.DatasetError, match="no condition ids"):
        rdata.select_conditions(records, [], source="m.jsonl")


def test_cli_evaluate_scores_only_the_named_waters(checkpoint, dataset_root, tmp_path, capsys):
    def evaluate(conditions: str) -> int:
        args = ["evaluate", "--checkpoint", str(checkpoint), "--data", str(dataset_root)]
        args += ["--split", "train", "--conditions", conditions, "--out", str(tmp_path / "r")]
        return main(args + ["--no-progress"])

    water = rdata.open_dataset(dataset_root).split("train")[0].condition
    assert evaluate(f"{water}, ") == 0, capsys.readouterr().err
    metrics = json.loads((tmp_path / "r" / checkpoint.parent.name / "metrics.json").read_text())
    assert metrics["conditions"] == [water] and len(metrics["clips"]) == 6
    assert evaluate(f"{water},ocean_nowhere") == 2
    err = capsys.readouterr().err
    assert "ocean_nowhere" in err and "metadata.jsonl" in err and water in err


def test_cli_predict_and_its_errors(checkpoint, dataset_root, tmp_path, capsys):
    clip = next((dataset_root / "train").glob("*_ASCEND/*.mp4"))
    assert main(["predict", str(clip), "--checkpoint", str(checkpoint)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    label, probability = first.split()
    assert label in rdata.open_dataset(dataset_root).classes and 0.0 < float(probability) <= 1.0

    broken = copy_dataset(dataset_root, tmp_path / "d")
    bad = next((broken / "train").glob("*_ASCEND/*.mp4"))
    bad.write_bytes(bad.read_bytes()[:300])
    assert main(["predict", str(bad), "--checkpoint", str(checkpoint)]) == 2
    assert bad.name in capsys.readouterr().err
    assert main(["predict", str(tmp_path / "none.mp4"), "--checkpoint", str(checkpoint)]) == 2
    assert "clip not found" in capsys.readouterr().err
    assert main(["predict", str(clip), "--checkpoint", str(tmp_path / "no.pt")]) == 2
    assert "checkpoint not found" in capsys.readouterr().err
    # A window model already scores every frame: --phases is refused, naming the checkpoint.
    assert main(["predict", str(clip), "--checkpoint", str(checkpoint), "--phases", "2"]) == 2
    err = capsys.readouterr().err
    assert str(checkpoint) in err and "--temporal-sampling whole" in err and "'window'" in err


def test_help_does_not_import_torch():
    code = "import sys, aqua_sim.cli as c; c.build_parser(); print('torch' in sys.modules)"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "False"
