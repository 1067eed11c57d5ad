"""RRCommNet's data side: the generated dataset's files, decoding, windows, crops and flips."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from helpers import (
    TINY_LABELS,
    copy_dataset,
    water_cast,
)
from torch.utils.data import DataLoader

from aqua_sim.rrcommnet import data as rdata

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_reader_matches_the_generated_files(dataset_root):
    dataset = rdata.open_dataset(dataset_root)
    class_lines = (dataset_root / "classInd.txt").read_text().split("\n")
    assert list(dataset.classes) == [line.split()[1] for line in class_lines if line]
    records = dataset.split("train")
    assert len(records) == 6
    assert sorted({r.label for r in records}) == sorted(TINY_LABELS)
    for r in records:
        assert r.path.is_file() and r.path.parent.name.endswith("_" + r.label)
        assert dataset.classes[r.label_id] == r.label
        frames = rdata.decode_all_frames(r.path, crop_px=48)
        assert len(frames) == r.frames  # the metadata's frame count is what decodes


def test_loader_workers_yield_the_right_labels(dataset_root):
    dataset = rdata.open_dataset(dataset_root)
    records = dataset.split("train")
    clips = rdata.TrainClips(
        records, dataset.classes, num_frames=8, frame_step=2, crop_px=48, seed=3
    )
    sampler = rdata.EpochSampler(len(records), seed=3, shuffle=False)
    loader = DataLoader(
        clips, batch_size=4, sampler=sampler, num_workers=2, worker_init_fn=rdata.worker_init
    )
    batches = list(loader)
    labels = torch.cat([y for _, y in batches]).tolist()
    # ASCEND and DESCEND may be mirrored (their mirror image is the same message), BATTERY_LOW
    # never is: in every case the label is the clip's own.
    assert labels == [r.label_id for r in records]
    assert batches[0][0].shape == (4, 8, 3, 48, 48) and batches[0][0].dtype == torch.float32
    # The same (epoch, clip) key gives the same sample in the main process as in a worker.
    x0, _ = clips[(0, 0)]
    torch.testing.assert_close(batches[0][0][0], x0, rtol=0, atol=0)
    x1, _ = clips[(1, 0)]
    assert not torch.equal(x0, x1)  # another epoch draws another window and crop


def test_frame_cache_gives_the_same_samples(dataset_root):
    dataset = rdata.open_dataset(dataset_root)
    records = dataset.split("train")
    kwargs = dict(num_frames=8, frame_step=2, crop_px=48, seed=1)
    cache = rdata.FrameCache(crop_px=48)
    cached = rdata.TrainClips(records, dataset.classes, cache=cache, **kwargs)
    plain = rdata.TrainClips(records, dataset.classes, **kwargs)
    for epoch in range(2):
        for index in range(len(records)):
            x, y = cached[(epoch, index)]
            x0, y0 = plain[(epoch, index)]
            assert y == y0
            torch.testing.assert_close(x, x0, rtol=0, atol=0)
    assert cache.nbytes == sum(r.frames for r in records) * 55 * 55 * 3
    size = dict(width=dataset.info["width"], height=dataset.info["height"])
    assert cache.nbytes == rdata.FrameCache.expected_nbytes(records, crop_px=48, **size)
    whole = rdata.WholeClips(records, crop_px=48, cache=cache)[0][0]
    assert whole.shape == (records[0].frames, 55, 55, 3)


def test_flips_only_where_the_mirror_image_is_a_known_message(dataset_root):
    records = rdata.open_dataset(dataset_root).split("train")
    # Relabel real clips as a left/right pair plus a direction-sensitive message.
    classes = ("TURN_LEFT", "TURN_RIGHT", "DANGER")
    fake = [
        rdata.ClipRecord(r.path, r.rel_path, i % 3, classes[i % 3], r.condition, r.frames)
        for i, r in enumerate(records[:3])
    ]
    kwargs = dict(num_frames=8, frame_step=2, crop_px=48, seed=0)
    flipping = rdata.TrainClips(fake, classes, flip=True, **kwargs)
    plain = rdata.TrainClips(fake, classes, flip=False, **kwargs)
    seen = {0: set(), 1: set(), 2: set()}
    for epoch in range(16):
        for index in range(3):
            x, label = flipping[(epoch, index)]
            y, plain_label = plain[(epoch, index)]
            assert plain_label == index
            seen[index].add(label)
            if label == index:
                torch.testing.assert_close(x, y, rtol=0, atol=0)
            else:  # mirrored: the label is the partner and the frames are flipped
                assert {index, label} == {0, 1}
                torch.testing.assert_close(x, rdata.hflip(y), rtol=0, atol=0)
    assert seen[0] == {0, 1} and seen[1] == {0, 1}
    assert seen[2] == {2}  # DANGER turns one way: never flipped


def test_mirror_tables_of_the_real_messages(dataset_root):
    classes = rdata.open_dataset(dataset_root).classes
    partners = rdata.mirror_partners(classes)
    safe = {classes[i] for i, p in enumerate(partners) if p == i}
    assert safe == {"YES", "NO", "ASCEND", "DESCEND"}
    assert all(p is None for c, p in zip(classes, partners, strict=True) if c not in safe)
    assert rdata.mirror_permutation(classes) == list(range(len(classes)))
    assert rdata.mirror_permutation(["GO_LEFT", "YES", "GO_RIGHT"]) == [2, 1, 0]


def test_training_window_loops_short_clips():
    rng = np.random.default_rng(0)
    assert rdata.training_window(10, num_frames=8, frame_step=2, rng=rng).tolist() == [
        0,
        2,
        4,
        6,
        8,
        0,
        2,
        4,
    ]
    for _ in range(20):
        w = rdata.training_window(100, num_frames=16, frame_step=2, rng=rng)
        assert len(w) == 16 and np.all(np.diff(w) == 2) and w[-1] < 100


def test_test_chunks_cover_the_whole_clip():
    chunks = rdata.test_chunks(150, num_frames=64, frame_step=1)
    assert [int(c[0]) for c in chunks] == [0, 64, 86]
    assert all(len(c) == 64 for c in chunks)
    assert set(np.concatenate(chunks).tolist()) == set(range(150))
    skip = rdata.test_chunks(128, num_frames=32, frame_step=2)
    assert [c.tolist()[:3] for c in skip] == [[0, 2, 4], [64, 66, 68]]
    assert rdata.test_chunks(20, num_frames=32, frame_step=1)[0].tolist()[18:23] == [
        18,
        19,
        0,
        1,
        2,
    ]


def test_whole_clip_sampling_spans_every_clip_in_order():
    rng = np.random.default_rng(0)
    for clip_frames in (20, 95, 611):  # shorter than, near and far beyond 32 frames
        test = rdata.test_chunks(clip_frames, num_frames=32, frame_step=2, sampling="whole")
        assert len(test) == 1 and len(test[0]) == 32
        segment = clip_frames / 32
        # The middle frame of each of 32 equal segments: first and last near the clip's ends.
        assert test[0][0] == int(segment / 2) and test[0][-1] == int(clip_frames - segment / 2)
        for _ in range(10):
            drawn = rdata.training_indices(
                clip_frames, num_frames=32, frame_step=2, sampling="whole", rng=rng
            )
            assert len(drawn) == 32 and np.all(np.diff(drawn) >= 0)
            assert drawn.min() >= 0 and drawn.max() < clip_frames
            # Each frame lies in its own segment, so the input spans the clip.
            edges = np.arange(33) * segment
            assert np.all((np.floor(edges[:-1]) <= drawn) & (drawn <= edges[1:]))
    draws = {
        tuple(rdata.training_indices(611, num_frames=32, frame_step=2, sampling="whole", rng=rng))
        for _ in range(5)
    }
    assert len(draws) == 5  # training draws differ
    with pytest.raises(ValueError, match="unknown temporal_sampling 'all'"):
        rdata.test_chunks(100, num_frames=8, frame_step=1, sampling="all")


def test_whole_clip_phases_stagger_the_frames_of_every_segment():
    # 320 frames in 32 segments of 10: K phases take frames (k + 0.5) * 10 / K of each segment.
    chunks = rdata.test_chunks(320, num_frames=32, frame_step=1, sampling="whole", phases=4)
    assert len(chunks) == 4
    assert [c[0] for c in chunks] == [1, 3, 6, 8] and [c[1] for c in chunks] == [11, 13, 16, 18]
    assert np.all(np.diff(np.stack(chunks), axis=0) > 0)  # distinct, in phase order
    one = rdata.test_chunks(320, num_frames=32, frame_step=1, sampling="whole", phases=1)
    assert np.array_equal(
        one[0], rdata.test_chunks(320, num_frames=32, frame_step=1, sampling="whole")[0]
    )
    with pytest.raises(ValueError, match="phases must be a whole number >= 1"):
        rdata.test_chunks(320, num_frames=32, frame_step=1, sampling="whole", phases=0)
    with pytest.raises(ValueError, match="temporal_sampling 'whole'"):
        rdata.test_chunks(320, num_frames=32, frame_step=1, sampling="window", phases=2)


def test_multiscale_crops_use_the_four_scales():
    rng = np.random.default_rng(0)
    sizes = set()
    for _ in range(200):
        top, left, size = rdata.multiscale_crop_box(128, 160, rng=rng)
        assert 0 <= top and top + size <= 128 and 0 <= left and left + size <= 160
        sizes.add(size)
    assert sizes == {128, 112, 96, 84}  # 1, 0.875, 0.75, 0.66 of the short side


def test_colour_jitter_tints_each_clip_alike_in_every_frame():
    frame = np.random.default_rng(1).integers(40, 200, (1, 64, 80, 3), dtype=np.uint8)
    frames = np.repeat(frame, 8, axis=0)
    plain = rdata.TrainTransform(crop_px=48)
    tinted = rdata.TrainTransform(crop_px=48, colour_jitter=0.4)
    base = plain(frames, rng=np.random.default_rng(5), flip=False)
    a = tinted(frames, rng=np.random.default_rng(5), flip=False)
    b = tinted(frames, rng=np.random.default_rng(6), flip=False)
    torch.testing.assert_close(a, tinted(frames, rng=np.random.default_rng(5), flip=False))
    torch.testing.assert_close(a, a[:1].expand_as(a))  # one tint for the whole clip
    assert not torch.allclose(a, base, atol=1.0) and not torch.allclose(a, b, atol=1.0)
    pixels = a + torch.tensor(rdata.PIXEL_MEAN).view(1, 3, 1, 1)
    assert pixels.min() >= -1e-3 and pixels.max() <= 255 + 1e-3
    # Off, the transform is the old one: same crop for the same generator state.
    torch.testing.assert_close(
        base,
        rdata.TrainTransform(crop_px=48, colour_jitter=0.0)(
            frames, rng=np.random.default_rng(5), flip=False
        ),
    )
    # The channel means move apart: a tint, not only a brightness change.
    shift = (a - base).mean(dim=(0, 2, 3))
    assert shift.max() - shift.min() > 2.0


def test_clip_normalisation_removes_a_water_cast():
    frames = np.random.default_rng(2).integers(20, 80, (8, 64, 80, 3), dtype=np.uint8)
    cast = water_cast(frames)
    for norm in ("dataset", "clip"):
        transform = rdata.TrainTransform(crop_px=48, input_norm=norm)
        a = transform(frames, rng=np.random.default_rng(3), flip=True)
        b = transform(cast, rng=np.random.default_rng(3), flip=True)
        if norm == "clip":
            torch.testing.assert_close(a, b, atol=1e-4, rtol=1e-4)
        else:  # the paper's fixed mean keeps the cast
            assert (a - b).abs().mean() > 10.0
    # Every crop of the test batch is standardised on its own, per channel.
    batch = rdata.TenCropTransform(crop_px=48, input_norm="clip")(cast)
    torch.testing.assert_close(batch.mean(dim=(1, 3, 4)), torch.zeros(10, 3), atol=1e-4, rtol=0)
    std = batch.std(dim=(1, 3, 4), correction=0)
    torch.testing.assert_close(std, torch.ones(10, 3), atol=1e-4, rtol=0)
    # A flat clip is not blown up into noise: the std floor keeps it at zero.
    flat = np.full((4, 55, 55, 3), 90, dtype=np.uint8)
    assert rdata.CenterCropTransform(crop_px=48, input_norm="clip")(flat).abs().max() == 0
    with pytest.raises(ValueError, match=r"unknown input_norm 'gray'.*'dataset', 'clip'"):
        rdata.normalize_input(torch.zeros(2, 3, 8, 8), "gray")


def test_ten_crop_test_batch():
    frames = np.random.default_rng(0).integers(0, 256, (64, 128, 160, 3), dtype=np.uint8)
    batch = rdata.TenCropTransform(crop_px=112)(frames)
    assert batch.shape == (10, 64, 3, 112, 112)
    clip = rdata.normalize(rdata.to_tensor(frames))
    torch.testing.assert_close(batch[0], clip[..., :112, :112])  # top-left corner
    torch.testing.assert_close(batch[3], clip[..., 16:, 48:])  # bottom-right corner
    torch.testing.assert_close(batch[4], clip[..., 8:120, 24:136])  # centre
    torch.testing.assert_close(batch[5:], batch[:5].flip(-1))  # the same five, mirrored
    unmirrored = rdata.TenCropTransform(crop_px=112, crops=5)(frames)
    assert unmirrored.shape == (5, 64, 3, 112, 112)
    torch.testing.assert_close(unmirrored, batch[:5])
    with pytest.raises(ValueError, match=r"crops must be one of \(10, 5\), got 7"):
        rdata.TenCropTransform(crop_px=112, crops=7)


def test_working_size_keeps_the_aspect():
    assert rdata.working_size(320, 256, 112) == (160, 128)
    assert rdata.working_size(320, 256, 64) == (91, 73)
    assert rdata.working_size(64, 64, 48) == (55, 55)
    assert rdata.working_size(80, 64, 112) == (140, 112)  # smaller than a crop: scaled up


# --- bad input ---------------------------------------------------------------------------------


def test_missing_dataset_and_files_are_named(tmp_path, dataset_root):
    with pytest.raises(rdata.DatasetError, match="dataset folder not found: .*nowhere"):
        rdata.open_dataset(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(rdata.DatasetError, match=r"empty/dataset\.json is missing"):
        rdata.open_dataset(tmp_path / "empty")
    broken = copy_dataset(dataset_root, tmp_path / "broken")
    with pytest.raises(rdata.DatasetError, match=r"annotations/test\.txt is missing"):
        rdata.open_dataset(broken).split("test")
    victim = rdata.open_dataset(broken).split("train")[0]
    victim.path.unlink()
    with pytest.raises(rdata.DatasetError, match=f"{victim.path.name} is listed in .*metadata"):
        rdata.open_dataset(broken).split("train")


def test_inconsistent_lists_are_refused(tmp_path, dataset_root):
    root = copy_dataset(dataset_root, tmp_path / "d")
    ann = root / "annotations" / "train.txt"
    lines = ann.read_text().splitlines()
    ann.write_text("\n".join(lines[1:]) + "\n")
    with pytest.raises(rdata.DatasetError, match=r"is not in .*annotations/train\.txt"):
        rdata.open_dataset(root).split("train")
    ann.write_text("\n".join(lines + ["train/01_X/extra.mp4 0"]) + "\n")
    with pytest.raises(rdata.DatasetError, match="lists 1 clips not in"):
        rdata.open_dataset(root).split("train")
    ann.write_text("\n".join(lines) + "\n")
    meta = root / "train" / "metadata.jsonl"
    rows = [json.loads(x) for x in meta.read_text().splitlines()]
    rows[0]["label"] = "NO"
    meta.write_text("".join(json.dumps(r) + "\n" for r in rows))
    with pytest.raises(rdata.DatasetError, match=r"metadata\.jsonl:1: label 'NO'"):
        rdata.open_dataset(root).split("train")
    (root / "classInd.txt").write_text("1 YES\n3 NO\n")
    with pytest.raises(rdata.DatasetError, match=r"classInd\.txt:2"):
        rdata.open_dataset(root)


def test_corrupt_and_short_videos_are_named(tmp_path, dataset_root):
    root = copy_dataset(dataset_root, tmp_path / "d")
    records = rdata.open_dataset(root).split("train")
    bad = records[0].path
    bad.write_bytes(b"\x00" * 64 + bad.read_bytes()[64:200])
    clips = rdata.TrainClips(
        records, rdata.open_dataset(root).classes, num_frames=8, frame_step=2, crop_px=48, seed=0
    )
    with pytest.raises(rdata.VideoDecodeError, match=bad.name):
        clips[(0, 0)]
    # Through a DataLoader worker the error still names the file.
    loader = DataLoader(
        clips, batch_size=2, sampler=rdata.EpochSampler(6, seed=0, shuffle=False), num_workers=1
    )
    with pytest.raises(Exception, match=bad.name):
        list(loader)
    short = records[1]
    with pytest.raises(rdata.VideoDecodeError, match=f"{short.path.name} decodes to 30 frames"):
        rdata.decode_frames(short.path, np.arange(40), crop_px=48)
