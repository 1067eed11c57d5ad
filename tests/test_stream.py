"""Streaming recognition (``predict --stream``) and transcript scores (``evaluate
--conversations``): the pure parts on hand-made windows, the stream on rendered clips."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from aqua_sim.cli import main
from aqua_sim.dataset import video
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import evaluate as reval
from aqua_sim.rrcommnet import stream, transcripts
from aqua_sim.rrcommnet.stream import WindowScore
from aqua_sim.rrcommnet.train import load_checkpoint, model_from_checkpoint

CLASSES = ["A", "B", "C"]


def _windows(labels, *, hop=0.5, width=2.0, p=0.9, compute=0.1):
    """Windows ending every ``hop`` s, each sure of its label (None: unsure of all)."""
    out = []
    for k, label in enumerate(labels):
        probs = np.full(3, 1 / 3) if label is None else np.full(3, (1 - p) / 2)
        if label is not None:
            probs[CLASSES.index(label)] = p
        end = width + k * hop
        out.append(WindowScore(end - width, end, tuple(probs), compute))
    return out


def test_transcribe_merges_runs_drops_flickers_and_unsure_windows():
    windows = _windows(["A", "A", "A", None, "B", "C", "C", None, "A", "A"])
    messages = stream.transcribe(windows, CLASSES, threshold=0.5, min_windows=2, hop_s=0.5)
    assert [m.label for m in messages] == ["A", "C", "A"]  # the lone B is a flicker
    first = messages[0]
    # Centres of the first and last A windows are 1.0 and 2.0 s; half a hop either side.
    assert (first.start_s, first.end_s, first.windows) == (0.75, 2.25, 3)
    assert first.confidence == pytest.approx(0.9)
    assert first.emitted_s == pytest.approx(2.5 + 0.1)  # its 2nd window ends at 2.5 s, + 0.1 s
    every = stream.transcribe(windows, CLASSES, threshold=0.5, min_windows=1, hop_s=0.5)
    assert [m.label for m in every] == ["A", "B", "C", "A"]
    assert stream.transcribe(windows, CLASSES, threshold=0.95, min_windows=1, hop_s=0.5) == []
    assert "no message" in stream.transcript_text([])


def test_stream_settings_are_checked():
    good = {"window_s": 2.0, "hop_s": 0.5, "threshold": 0.5, "crops": 1, "min_windows": 1}
    stream.check_stream_settings(**good)
    for field, value, flag in (
        ("hop_s", 3.0, "--hop"),
        ("window_s", 0.0, "--window"),
        ("threshold", 1.5, "--threshold"),
        ("crops", 3, "--window-crops"),
        ("min_windows", 0, "--min-windows"),
    ):
        with pytest.raises(ValueError, match=flag):
            stream.check_stream_settings(**(good | {field: value}))


def test_alignment_accuracy_and_edit_distance():
    truth = ["START", "YES", "GO", "STOP"]
    pairs = transcripts.align(truth, ["START", "NO", "GO", "STOP", "STOP"])
    assert pairs == [(0, 0), (1, 1), (2, 2), (3, 3), (None, 4)]
    seg = [{"label": label, "segment": [4.0 * k, 4.0 * k + 3.0]} for k, label in enumerate(truth)]
    said = [
        {"label": "START", "segment": [0.5, 2.5], "emitted_s": 3.5, "confidence": 0.9},
        {"label": "GO", "segment": [8.0, 11.0], "emitted_s": 10.0, "confidence": 0.8},
        {"label": "STOP", "segment": [12.0, 15.0], "emitted_s": 15.5, "confidence": 0.7},
        {"label": "STOP", "segment": [16.0, 17.0], "emitted_s": 17.0, "confidence": 0.2},
    ]
    score = transcripts.score_transcript(seg, said)
    assert (score["transcribed"], score["deletions"], score["insertions"]) == (3, 1, 1)
    assert score["edits"] == 2 and score["substitutions"] == 0
    assert score["latencies_s"] == pytest.approx([0.5, -1.0, 0.5])
    summary = transcripts.summarize_conversations([seg], [said])
    o = summary["overall"]
    assert o["transcription_accuracy"] == pytest.approx(0.75)
    assert o["edit_distance"] == pytest.approx(0.5)
    assert o["latency_s_median"] == pytest.approx(0.5)
    per = summary["per_message"]
    assert per["YES"]["transcription_accuracy"] == 0.0 and per["GO"]["transcription_accuracy"] == 1
    # START: tIoU of [0.5, 2.5] and [0, 3] is 2/3 -> AP 1; YES never said -> 0; STOP: the
    # confident one hits, the second is a false positive after it -> AP 1.
    assert per["START"]["ap_tiou_0.5"] == 1.0 and per["YES"]["ap_tiou_0.5"] == 0.0
    assert per["STOP"]["ap_tiou_0.5"] == 1.0
    assert o["map_tiou_0.5"] == pytest.approx(0.75)


def test_average_precision_ranks_by_confidence():
    truth = [[{"label": "A", "segment": [0, 4]}], [{"label": "A", "segment": [0, 4]}]]
    said = [
        [{"label": "A", "segment": [10, 12], "confidence": 0.9}],  # wrong place, most sure
        [{"label": "A", "segment": [0, 4], "confidence": 0.5}],
    ]
    # precision 0 then 1/2 at recall 1/2: AP = 1/2 * 1/2
    assert transcripts.average_precision(truth, said, "A") == pytest.approx(0.25)
    assert transcripts.average_precision(truth, said, "B") is None


# -- on rendered clips ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def long_video(dataset_root, tmp_path_factory):
    """The tiny dataset's clips one after the other in one video, with where each is."""
    records = rdata.open_dataset(dataset_root).split("train")
    frames, truth, t = [], [], 0.0
    for record in records:
        clip = video.read_frames(dataset_root / record.rel_path)
        fps = video.probe(dataset_root / record.rel_path)["fps"]
        frames.append(clip)
        truth.append(
            {
                "label": record.label,
                "segment": [t, t + len(clip) / fps],
                "robot": "speaker",
                "frames": len(clip),
            }
        )
        t += len(clip) / fps
    path = tmp_path_factory.mktemp("stream") / "long.mp4"
    video.write_video(path, np.concatenate(frames), fps=fps)
    return path, truth, fps, records


@pytest.mark.usefixtures("one_torch_thread")
def test_a_window_on_one_clip_scores_as_predict_does(tiny_checkpoint, long_video):
    path, truth, fps, _ = long_video
    model, classes = model_from_checkpoint(load_checkpoint(tiny_checkpoint), tiny_checkpoint)
    seconds = truth[0]["frames"] / fps
    result = stream.stream_video(
        model, path, classes=classes, window_s=seconds, hop_s=seconds, crops=10
    )
    assert result.frames == sum(m["frames"] for m in truth)
    assert len(result.windows) == len(truth)
    # The long video is re-encoded, so a window is compared with predict on the same frames.
    decoded = torch.from_numpy(rdata.decode_all_frames(path, crop_px=model.config.crop_px))
    start = 0
    for window, message in zip(result.windows, truth, strict=True):
        assert (window.start_s, window.end_s) == pytest.approx(message["segment"])
        frames = decoded[start : start + message["frames"]]
        start += message["frames"]
        expected, _, _ = reval.predict_frames(model, frames, classes=classes)
        np.testing.assert_allclose(window.probabilities, expected.numpy(), atol=1e-5)
    # Hops shorter than the window: one window per hop once the first is full, one at the end.
    half = stream.stream_video(model, path, classes=classes, window_s=1.0, hop_s=0.4)
    ends = [w.end_s for w in half.windows]
    assert ends[0] == pytest.approx(1.0) and ends[-1] == pytest.approx(result.duration_s)
    assert np.allclose(np.diff(ends)[:-1], 12 / fps)  # 0.4 s at 30 fps is 12 frames
    assert all(abs(sum(w.probabilities) - 1) < 1e-5 for w in half.windows)


@pytest.mark.usefixtures("one_torch_thread")
def test_predict_stream_prints_a_transcript(tiny_checkpoint, long_video, tmp_path, capsys):
    path, truth, _, _ = long_video
    out = tmp_path / "transcript.json"
    argv = ["predict", "--stream", str(path), "--checkpoint", str(tiny_checkpoint)]
    argv += ["--window", "1", "--hop", "0.5", "--threshold", "0", "--min-windows", "1"]
    assert main(argv + ["--json", str(out), "--threads", "1"]) == 0
    captured = capsys.readouterr()
    assert "x real time" in captured.err
    saved = json.loads(out.read_text())
    lines = captured.out.strip().splitlines()
    assert len(lines) == len(saved["messages"]) >= 1  # threshold 0: every window says something
    assert saved["messages"][0]["segment"][0] == 0.25  # centre of the first window less 0.25 s
    assert saved["real_time_factor"] > 0
    assert (
        main(["predict", "--stream", str(path), "--checkpoint", str(tiny_checkpoint), "--hop", "9"])
        == 2
    )
    assert "--hop" in capsys.readouterr().err


@pytest.mark.usefixtures("one_torch_thread")
def test_evaluate_conversations_scores_the_transcripts(
    tiny_checkpoint, long_video, tmp_path, capsys
):
    """A conversation dataset laid out by hand around the long video (the generator's own
    conversation clips are tested in test_conversations.py)."""
    path, truth, fps, _ = long_video
    root = tmp_path / "talks"
    (root / "test" / "conversations").mkdir(parents=True)
    (root / "test" / "conversations" / "talk.mp4").write_bytes(path.read_bytes())
    record = {
        "clip_id": "talk",
        "file_name": "conversations/talk.mp4",
        "fps": fps,
        "segments": truth + [{"label": "YES", "segment": [0.0, 1.0], "robot": "listener"}],
    }
    (root / "test" / "metadata.jsonl").write_text(json.dumps(record) + "\n")
    out = tmp_path / "report"
    argv = [
        "evaluate",
        "--conversations",
        "--data",
        str(root),
        "--checkpoint",
        str(tiny_checkpoint),
        "--out",
        str(out),
        "--window",
        "1",
        "--threshold",
        "0",
        "--min-windows",
        "1",
        "--no-progress",
        "--threads",
        "1",
    ]
    assert main(argv) == 0
    assert "transcription accuracy" in capsys.readouterr().out
    report = json.loads((out / "conversations.json").read_text())
    assert report["overall"]["messages"] == len(truth)  # the speaker's, not the listener's
    assert report["clips"][0]["truth"] == [m["label"] for m in truth]
    said = json.loads((out / "transcripts.jsonl").read_text())["messages"]
    assert report["clips"][0]["said"] == [m["label"] for m in said]
    accuracy = report["overall"]["transcription_accuracy"]
    expected = transcripts.score_transcript(truth, said)["transcribed"] / len(truth)
    assert accuracy == pytest.approx(expected)
    assert main(argv[:-2] + ["--robot", "listener", "--checkpoint", str(tiny_checkpoint)]) == 2
    assert "one --checkpoint" in capsys.readouterr().err
