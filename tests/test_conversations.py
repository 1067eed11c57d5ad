"""Conversations: turn-taking, both robots flown through a conversation, and ``generate
--conversations`` (layout, ground truth, resume, validate) with ``evaluate --conversations``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aqua_sim.cli import main
from aqua_sim.dataset import files
from aqua_sim.dataset.conversations_run import activitynet
from aqua_sim.render.companion import LISTENER_OFFSET_M
from aqua_sim.sim import conversation, rotations
from aqua_sim.sim.gestures import load_gestures

FEW = ("ascend", "descend", "yes", "no")


def test_turn_taking():
    gestures = load_gestures()
    for seed in range(20):
        messages = 2 + seed % 5
        turns = conversation.plan_turns(gestures, messages, np.random.default_rng(seed))
        assert turns[:2] == [("speaker", "start_communication"), ("listener", "yes")]
        assert turns[-1] == ("listener", "yes")
        spoken = [g for robot, g in turns if robot == "speaker"]
        assert len(spoken) == messages
        assert all(
            a != b for a, b in zip(spoken[:-1], spoken[1:], strict=True)
        )  # never twice in a row
        assert not set(spoken[:-1]) & conversation.TRAVELLING  # ascending ends the talk
    without_opening = {k: v for k, v in gestures.items() if k in FEW}
    turns = conversation.plan_turns(without_opening, 3, np.random.default_rng(0))
    assert [r for r, _ in turns] == ["speaker"] * 3 + ["listener"]
    with pytest.raises(ValueError, match="2-6"):
        conversation.plan_turns(gestures, 7, np.random.default_rng(0))


def test_both_robots_fly_one_conversation():
    gestures = {k: v for k, v in load_gestures().items() if k in FEW}
    talk = conversation.simulate_conversation(
        gestures, messages=3, rng=np.random.default_rng(3), fps=5.0
    )
    again = conversation.simulate_conversation(
        gestures, messages=3, rng=np.random.default_rng(3), fps=5.0
    )
    np.testing.assert_array_equal(talk.speaker.qpos, again.speaker.qpos)  # one seed, one talk
    assert talk.turns == again.turns
    assert talk.listener.num_frames == talk.speaker.num_frames
    spans = [(t.start_s, t.end_s) for t in talk.turns]
    assert all(
        a[1] < b[0] for a, b in zip(spans[:-1], spans[1:], strict=True)
    )  # one message at a time
    assert spans[-1][1] < talk.speaker.duration_s
    labels = talk.frame_labels()
    for turn in talk.turns:
        first, last = turn.frames(talk.fps)
        ids = labels[f"{turn.robot}_label_id"]
        assert np.all(ids[first : last + 1] == turn.label_id)
        assert ids[first - 1] == conversation.NONE_ID
        who = conversation.GESTURING[turn.robot]
        assert np.all(labels["gesturing"][first : last + 1] == who)
    # Between messages the speaker comes back to level: its up axis points up again.
    for turn in talk.turns[1:]:
        first, _ = turn.frames(talk.fps)
        up = rotations.to_matrix(talk.speaker.quat[first])[:, 2]
        assert up[2] > 0.95, (turn.label, up)
    answer = [t for t in talk.turns if t.robot == "listener"][-1]
    first, last = answer.frames(talk.fps)
    nod = [rotations.to_matrix(q)[2, 0] for q in talk.listener.quat[first : last + 1]]
    assert max(np.abs(nod)) > 0.2  # the listener's YES pitches its nose


@pytest.fixture(scope="module")
def talks(tmp_path_factory):
    out = tmp_path_factory.mktemp("talks") / "talks"
    argv = ["generate", "--conversations", "2", "--gestures", ",".join(FEW), "--conditions",
            "pool_training_tank", "--size", "64x64", "--fps", "5", "--workers", "2", "--out",
            str(out)]  # fmt: skip
    assert main(argv) == 0
    return out, argv


@pytest.mark.slow
def test_generate_conversations_layout_and_ground_truth(talks, capsys):
    out, _ = talks
    assert main(["validate", str(out)]) == 0
    assert "OK: 2 clips" in capsys.readouterr().out
    records = [json.loads(line) for line in (out / "train" / "metadata.jsonl").open()]
    assert [r["clip_id"] for r in records] == [f"TALK__pool_training_tank__0{k}" for k in (0, 1)]
    assert [r["viewpoint"] for r in records] == ["head_on", "side"]
    segments = json.loads((out / "annotations" / "train_segments.json").read_text())
    assert segments == activitynet("train", records)
    for record in records:
        entry = segments["database"][record["clip_id"]]
        assert entry["duration"] == record["duration_s"]
        robots = [s["robot"] for s in record["segments"]]
        assert robots[-1] == "listener" and robots.count("speaker") >= 2
        assert record["messages"] == [s["label"] for s in record["segments"]
                                      if s["robot"] == "speaker"]  # fmt: skip
        truth = files.read_npz(out / "ground_truth" / f"{record['clip_id']}.npz")
        assert len(truth["gesturing"]) == record["frames"]
        # The listener keeps near its place in front of the camera. It holds attitude, not
        # position, so its start noise (a few cm/s, a few deg) lets it coast as it hovers:
        # 0.13-0.39 m in 25 s for conversation seeds 0-3, and 0.39 m in these clips.
        gap = np.linalg.norm(truth["listener_qpos"][:, :3] - truth["camera_pos"], axis=1)
        assert np.allclose(gap, np.linalg.norm(LISTENER_OFFSET_M), atol=0.5)
        assert np.isfinite(truth["bbox_xyxy"]).all(axis=1).mean() > 0.5  # the speaker in view


@pytest.mark.slow
def test_conversations_resume_and_refuse_other_settings(talks, capsys):
    out, argv = talks
    video = out / "train" / "conversations" / "TALK__pool_training_tank__01.mp4"
    before = files.file_sha256(video)
    video.unlink()
    assert main(argv) == 0
    assert "1 made now, 1 already there" in capsys.readouterr().out
    assert files.file_sha256(video) == before  # the same clip again, from its seed
    assert main(argv[:-2] + ["--out", str(out), "--fps", "6"]) == 2
    assert "other settings" in capsys.readouterr().err
    assert main(argv + ["--layers", "mask"]) == 2
    assert main(["validate", str(out)]) == 0


@pytest.mark.slow
def test_validate_finds_a_conversation_clip_without_its_labels(talks, tmp_path, capsys):
    import shutil

    out = shutil.copytree(talks[0], tmp_path / "talks")
    truth = out / "ground_truth" / "TALK__pool_training_tank__00.npz"
    arrays = dict(np.load(truth))
    del arrays["gesturing"]
    files.write_npz(truth, arrays)
    assert main(["validate", str(out)]) == 1
    assert f"ground_truth/{truth.name}: no 'gesturing'" in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.usefixtures("one_torch_thread")
def test_evaluate_conversations_on_generated_clips(talks, tiny_checkpoint, tmp_path, capsys):
    out, _ = talks
    report = tmp_path / "report"
    argv = ["evaluate", "--conversations", "--data", str(out), "--split", "train",
            "--checkpoint", str(tiny_checkpoint), "--out", str(report), "--window", "3",
            "--hop", "1", "--no-progress", "--threads", "1"]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads((report / "conversations.json").read_text())
    records = [json.loads(line) for line in (out / "train" / "metadata.jsonl").open()]
    assert summary["overall"]["messages"] == sum(len(r["messages"]) for r in records)
    assert [c["truth"] for c in summary["clips"]] == [r["messages"] for r in records]
    assert "transcription accuracy" in capsys.readouterr().out
