"""The dataset generator: seeds, plan, writers, worker pool, and end-to-end runs of a tiny dataset.

The end-to-end tests render 2 messages x 2 conditions (one train, one test) of short clips at a
small size with the real simulator and renderer: the files round-trip, a run killed part-way
and resumed is byte for byte an uninterrupted one, the worker count changes nothing.
"""

import dataclasses
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aqua_sim import dataset
from aqua_sim.dataset import files
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset.pool import Task, run_tasks
from aqua_sim.io import atomic_open, write_text
from aqua_sim.sim.gestures import load_gestures

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent


# -- seeds and plan ---------------------------------------------------------------------------


class _G:  # the few attributes of a Gesture the plan reads
    def __init__(self, id, label, index):
        self.id, self.label, self.index = id, label, index


class _C:
    def __init__(self, id, split):
        self.id, self.split = id, split


GESTURES = [_G("battery_low", "BATTERY_LOW", 1), _G("u_turn", "U_TURN", 15)]
CONDITIONS = [_C("pool_tiles", "train"), _C("ocean_murky", "test")]


def test_clip_seeds_are_stable_and_distinct():
    # Fixed across processes and Python versions: no salted hash() anywhere.
    script = (
        "from aqua_sim.dataset import clip_seed;print(clip_seed(0, 'battery_low', 'pool_tiles', 0))"
    )
    env = dict(os.environ, PYTHONHASHSEED="123")
    other = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    ).stdout.strip()
    assert int(other) == dataset.clip_seed(0, "battery_low", "pool_tiles", 0)
    seeds = {
        dataset.clip_seed(s, g, c, k)
        for s in (0, 1)
        for g in ("a", "b")
        for c in ("x", "y")
        for k in range(3)
    }
    assert len(seeds) == 24
    assert all(0 <= s < 2**53 for s in seeds)
    assert dataset.scene_seed(0, "x") != dataset.scene_seed(1, "x")
    assert dataset.scene_seed(0, "x") != dataset.clip_seed(0, "x", "x", 0)


def test_clip_generators_are_independent_streams():
    sim_a, render_a = dataset.clip_generators(42)
    sim_b, render_b = dataset.clip_generators(42)
    assert sim_a.random() == sim_b.random() and render_a.random() == render_b.random()
    sim, render = dataset.clip_generators(42)
    assert sim.random() != render.random()


def test_plan_ids_folders_labels_and_order_independence():
    jobs = dataset.plan_jobs(GESTURES, CONDITIONS, instances=2, seed=7, num_classes=15)
    assert [j.clip_id for j in jobs] == [
        "BATTERY_LOW__pool_tiles__00",
        "BATTERY_LOW__pool_tiles__01",
        "BATTERY_LOW__ocean_murky__00",
        "BATTERY_LOW__ocean_murky__01",
        "U_TURN__pool_tiles__00",
        "U_TURN__pool_tiles__01",
        "U_TURN__ocean_murky__00",
        "U_TURN__ocean_murky__01",
    ]
    first = jobs[0]
    assert first.file_name == "01_BATTERY_LOW/BATTERY_LOW__pool_tiles__00.mp4"
    assert first.label_id == 0 and first.split == "train"
    assert jobs[-1].class_dir == "15_U_TURN" and jobs[-1].label_id == 14
    assert jobs[-1].split == "test"
    # A clip's seed does not depend on which other clips are planned, or in what order.
    alone = dataset.plan_jobs(GESTURES[1:], CONDITIONS[::-1], instances=2, seed=7, num_classes=15)
    by_id = {j.clip_id: j for j in jobs}
    assert all(by_id[j.clip_id] == j for j in alone)
    # The scene seed is per condition.
    assert len({j.scene_seed for j in jobs}) == 2


def test_plan_draws_a_robot_colour_per_clip_only_when_asked():
    from aqua_sim.conditions import ROBOT_COLOURS

    kwargs = dict(instances=40, seed=7, num_classes=15)
    plain = dataset.plan_jobs(GESTURES, CONDITIONS, **kwargs)
    drawn = dataset.plan_jobs(GESTURES, CONDITIONS, robot_colour="per-clip", **kwargs)
    assert all(j.robot_colour is None for j in plain)
    assert all(j.robot_colour in ROBOT_COLOURS for j in drawn)
    assert len({j.robot_colour for j in drawn}) == len(ROBOT_COLOURS)  # 160 draws of 8
    # The colour has a seed of its own: every other field, the clip's seed included, is kept.
    assert [dataclasses.replace(j, robot_colour=None) for j in drawn] == plain
    again = dataset.plan_jobs(GESTURES[::-1], CONDITIONS, robot_colour="per-clip", **kwargs)
    by_id = {j.clip_id: j.robot_colour for j in drawn}
    assert all(by_id[j.clip_id] == j.robot_colour for j in again)
    with pytest.raises(dataset.DatasetError, match="valid choices are condition, per-clip"):
        dataset.plan_jobs(GESTURES, CONDITIONS, robot_colour="yellow", **kwargs)


def test_plan_refuses_an_unknown_split():
    with pytest.raises(dataset.DatasetError, match="split"):
        dataset.plan_jobs(GESTURES, [_C("x", "validation")], instances=1, seed=0, num_classes=15)


def test_class_folders_sort_in_class_order():
    names = [fmt.class_folder(i, f"C{i}", 15) for i in (1, 2, 10, 15)]
    assert names == sorted(names) == ["01_C1", "02_C2", "10_C10", "15_C15"]
    assert fmt.class_folder(3, "X", 150) == "003_X"


# -- writers ----------------------------------------------------------------------------------


def test_npz_bytes_are_deterministic_and_load_with_numpy(tmp_path):
    arrays = {"t": np.arange(5) / 30.0, "pos": np.ones((5, 3)), "box": np.full((5, 4), np.nan)}
    files.write_npz(tmp_path / "a.npz", arrays)
    time.sleep(1.1)  # numpy's own savez would stamp a new time here
    files.write_npz(tmp_path / "b.npz", arrays)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    loaded = np.load(tmp_path / "a.npz")
    assert set(loaded.files) == set(arrays)
    np.testing.assert_array_equal(loaded["pos"], arrays["pos"])
    assert np.isnan(loaded["box"]).all()
    with pytest.raises(TypeError):
        files.write_npz(tmp_path / "c.npz", {"x": np.array([{}], dtype=object)})
    assert not (tmp_path / "c.npz").exists()


def test_layers_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    depth = [rng.uniform(0.2, 30.0, (12, 16)).astype(np.float32) for _ in range(3)]
    depth[1][0, 0] = np.inf  # open water: stored as the farthest value
    mask = [rng.random((12, 16)) > 0.5 for _ in range(3)]
    files.write_npz(tmp_path / "l.npz", files.encode_layers(depth, mask))
    back = files.decode_layers(tmp_path / "l.npz")
    assert back["depth_m"].shape == (3, 12, 16) and back["mask"].shape == (3, 12, 16)
    err = np.abs(back["depth_m"] - np.minimum(np.stack(depth), fmt.DEPTH_MAX_M))
    assert err.max() <= 0.0005 + 1e-6  # millimetre steps
    np.testing.assert_array_equal(back["mask"], np.stack(mask))
    only_mask = files.encode_layers(None, mask)
    assert "depth_png" not in only_mask


def test_atomic_open_leaves_old_content_on_failure(tmp_path):
    target = tmp_path / "x.txt"
    write_text(target, "old\n")
    with pytest.raises(KeyError):
        with atomic_open(target, "w") as f:
            f.write("new, half written")
            raise KeyError("crash")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]


def test_metadata_survives_a_torn_last_line(tmp_path):
    path = tmp_path / "metadata.jsonl"
    fmt.append_record(path, {"clip_id": "b", "file_name": "x/b.mp4", "label_id": 1})
    fmt.append_record(path, {"clip_id": "a", "file_name": "x/a.mp4", "label_id": 0})
    with open(path, "a") as f:
        f.write('{"clip_id": "c", "file_na')  # killed mid-write
    records, bad = fmt.read_records(path)
    assert [r["clip_id"] for r in records] == ["b", "a"] and bad == 1
    fmt.write_records(path, records)
    assert [json.loads(line)["clip_id"] for line in path.read_text().splitlines()] == ["a", "b"]
    assert fmt.annotation_lines("train", records) == "train/x/a.mp4 0\ntrain/x/b.mp4 1\n"


def test_class_index_round_trip(tmp_path):
    write_text(tmp_path / "classInd.txt", fmt.class_index_text(["A", "B_C"]))
    assert (tmp_path / "classInd.txt").read_text() == "1 A\n2 B_C\n"
    assert fmt.read_class_index(tmp_path / "classInd.txt") == ("A", "B_C")


def test_stale_temporaries_are_removed(tmp_path):
    (tmp_path / "train" / "01_A").mkdir(parents=True)
    stale = tmp_path / "train" / "01_A" / ".x.mp4.123.tmp"
    stale.write_bytes(b"half")
    keep = tmp_path / "train" / "01_A" / "x.mp4"
    keep.write_bytes(b"whole")
    assert files.remove_stale_temporaries(tmp_path) == 1
    assert not stale.exists() and keep.exists()


# -- worker pool ------------------------------------------------------------------------------


def _handler():
    import pool_handlers

    return pool_handlers.Echo


def test_pool_runs_every_task_and_reports_failures_and_deaths():
    tasks = [
        Task(f"t{i}", g, (g, v))
        for i, (g, v) in enumerate(
            [("a", 1), ("a", 2), ("b", "boom"), ("b", 3), ("a", "die"), ("c", 4), ("c", 5)]
        )
    ]
    results = {r.key: r for r in run_tasks(tasks, handler_factory=_handler(), workers=2)}
    assert set(results) == {t.key for t in tasks}
    assert [results[k].value["value"] for k in ("t0", "t1", "t3", "t5", "t6")] == [2, 4, 6, 8, 10]
    assert not results["t2"].ok and results["t2"].error == "ValueError: boom requested"
    assert "Traceback" in results["t2"].detail
    assert (
        not results["t4"].ok
        and "died" in results["t4"].error
        and "exit code 3" in results["t4"].error
        and "2 tries" in results["t4"].error
    )  # retried once, died again
    # Workers stay with a group: a worker's history is contiguous runs of groups.
    for r in results.values():
        if r.ok:
            seen = r.value["groups_seen"]
            runs = [g for i, g in enumerate(seen) if i == 0 or seen[i - 1] != g]
            assert len(runs) == len(set(runs))


def test_pool_retries_a_task_whose_worker_crashed_once(tmp_path):
    tasks = [
        Task("t0", "a", ("a", 1)),
        Task("t1", "a", ("a", ["crash-once", str(tmp_path / "m")])),
        Task("t2", "a", ("a", 2)),
        Task("t3", "b", ("b", 3)),
    ]
    results = {r.key: r for r in run_tasks(tasks, handler_factory=_handler(), workers=1)}
    assert all(r.ok for r in results.values()) and results["t1"].value == "survived"
    assert results["t1"].retried_after == "worker process died (signal 11)"
    assert [results[k].retried_after for k in ("t0", "t2", "t3")] == ["", "", ""]
    (tmp_path / "m").unlink()
    once = list(run_tasks(tasks[1:2], handler_factory=_handler(), workers=1, retries_after_death=0))
    assert not once[0].ok and once[0].error == "worker process died (signal 11)"


def test_pool_passes_the_environment_to_workers():
    tasks = [Task("x", "g", ("g", "env"))]
    (result,) = run_tasks(
        tasks, handler_factory=_handler(), workers=1, env={"AQUA_SIM_TEST_ENV": "yes"}
    )
    assert result.ok and result.value == "yes"


def test_pool_stops_early_when_asked():
    tasks = [Task(f"t{i}", "g", ("g", i)) for i in range(6)]
    got = []
    for r in run_tasks(
        tasks, handler_factory=_handler(), workers=1, should_stop=lambda: len(got) >= 2
    ):
        got.append(r)
    assert 2 <= len(got) < 6


# -- argument checks (no rendering) ----------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"size": (321, 256)}, "even"),
        ({"size": (8, 8)}, "from 16"),
        ({"fps": 0}, "fps"),
        ({"fps": float("nan")}, "fps"),
        ({"instances": 0}, "instances"),
        ({"seed": -1}, "seed"),
        ({"workers": 0}, "workers"),
        ({"layers": ["normals"]}, "valid: depth, mask"),
        ({"gestures": ["battery_lo"]}, "valid: .*battery_low"),
        ({"max_duration_s": -1.0}, "max_duration_s"),
        ({"robot_colour": "blue"}, "valid choices are condition, per-clip"),
    ],
)
def test_bad_arguments_are_refused_before_anything_is_written(tmp_path, kwargs, message):
    out = tmp_path / "out"
    with pytest.raises(dataset.DatasetError, match=message):
        dataset.generate_dataset(out, progress=False, **kwargs)
    assert not out.exists()


def test_an_out_that_is_a_file_is_refused(tmp_path):
    out = tmp_path / "file"
    out.write_text("x")
    with pytest.raises(dataset.DatasetError, match="not a folder"):
        dataset.generate_dataset(out, progress=False)


def test_a_foreign_non_empty_out_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(dataset.DatasetError, match="not an aqua-sim dataset"):
        dataset.generate_dataset(
            tmp_path, gestures=["battery_low"], progress=False, conditions=[_tiny_conditions()[0]]
        )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def _tiny_conditions():
    """One train and one test condition (the first of each in file order)."""
    from aqua_sim.conditions import load_conditions

    conditions = list(load_conditions().values())
    train = next(c.id for c in conditions if c.split == "train")
    test = next(c.id for c in conditions if c.split == "test")
    return [train, test]


# -- end to end: a tiny dataset, really rendered ------------------------------------------------

TINY = dict(
    gestures=["battery_low", "u_turn"],
    size=(64, 48),
    fps=15.0,
    max_duration_s=0.6,
    layers=("depth", "mask"),
    seed=3,
)
TINY_FRAMES = 9  # 0.6 s at 15 frames/s


def _tree(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` by relative path (the lock file is not part of a dataset)."""
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != fmt.LOCK_FILE
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run with 2 workers: 2 messages x (1 train + 1 test condition)."""
    out = tmp_path_factory.mktemp("reference")
    report = dataset.generate_dataset(
        out, conditions=_tiny_conditions(), workers=2, progress=False, **TINY
    )
    assert report.ok, report.summary()
    assert report.made == 4 and report.frames == 4 * TINY_FRAMES
    return out


def test_tiny_dataset_round_trips(reference):
    from aqua_sim.dataset import video
    from aqua_sim.dataset.tools import validate_dataset

    num_classes = len(load_gestures())  # the 15 messages, and any file a user added
    info = json.loads((reference / "dataset.json").read_text())
    assert info["num_classes"] == num_classes and len(info["classes"]) == num_classes
    assert (info["width"], info["height"], info["fps"]) == (64, 48, 15.0)
    assert info["splits"]["train"]["clips"] == 2 and info["splits"]["test"]["clips"] == 2
    assert info["master_seed"] == 3 and info["config"]["layers"] == ["depth", "mask"]
    train_id, test_id = _tiny_conditions()
    assert set(info["config"]["conditions"]) == {train_id, test_id}
    classes = (reference / "classInd.txt").read_text().splitlines()
    assert classes[0] == "1 BATTERY_LOW" and len(classes) == num_classes
    for split, condition in (("train", train_id), ("test", test_id)):
        records = [
            json.loads(line)
            for line in (reference / split / "metadata.jsonl").read_text().splitlines()
        ]
        assert [r["clip_id"] for r in records] == sorted(r["clip_id"] for r in records)
        assert {r["label"] for r in records} == {"BATTERY_LOW", "U_TURN"}
        annotations = (reference / "annotations" / f"{split}.txt").read_text().splitlines()
        assert annotations == [f"{split}/{r['file_name']} {r['label_id']}" for r in records]
        for r in records:
            assert r["condition"] == condition and r["split"] == split and r["truncated"]
            assert r["file_name"] == f"{r['label_id'] + 1:02d}_{r['label']}/{r['clip_id']}.mp4"
            assert r["clip_id"] == f"{r['label']}__{condition}__00"
            assert r["seed"] == dataset.clip_seed(3, r["message"], condition, 0)
            assert r["frames"] == TINY_FRAMES and r["duration_s"] == pytest.approx(0.6)
            frames = video.read_frames(reference / split / r["file_name"])
            assert frames.shape == (TINY_FRAMES, 48, 64, 3)
            assert frames.std() > 3.0  # not blank
            truth = np.load(reference / "ground_truth" / f"{r['clip_id']}.npz")
            np.testing.assert_allclose(truth["t"], np.arange(TINY_FRAMES) / 15.0, atol=1e-9)
            assert truth["quat"].shape == (TINY_FRAMES, 4)
            np.testing.assert_allclose(np.linalg.norm(truth["quat"], axis=1), 1.0, atol=1e-6)
            assert truth["camera_pos"].shape == (TINY_FRAMES, 3)
            assert truth["camera_quat"].shape == (TINY_FRAMES, 4)
            # Flown as written and seen: the record says so, the ground truth per frame.
            assert r["flight"]["flown_as_written"] and r["flight"]["worst_error_deg"] < 5.0
            assert r["flight"]["nominal_duration_s"] > r["duration_s"]  # a truncated clip
            visible = truth["robot_visible"]
            assert visible.dtype == bool and visible.shape == (TINY_FRAMES,)
            assert r["visible_frames"] == pytest.approx(visible.mean(), abs=1e-4)
            assert r["visible_frames"] >= 0.95 and r["camera_distance_m"] >= 0.7
            assert 0.0 < r["camera_distance_scale"] <= 1.0
            contrast = truth["robot_contrast_levels"][visible]
            assert (contrast >= 8.0).all() and (truth["robot_visible_share"][visible] >= 0.25).all()
            boxes = truth["bbox_xyxy"]
            assert boxes.shape == (TINY_FRAMES, 4) and np.isfinite(boxes).all(axis=1).any()
            seen = boxes[np.isfinite(boxes).all(axis=1)]
            assert (seen[:, 0] < seen[:, 2]).all() and (seen[:, 1] < seen[:, 3]).all()
            layers = files.decode_layers(reference / "layers" / f"{r['clip_id']}.npz")
            assert layers["depth_m"].shape == layers["mask"].shape == (TINY_FRAMES, 48, 64)
            assert layers["mask"].any(axis=(1, 2)).any()  # the robot is in view
            robot_depth = layers["depth_m"][layers["mask"]]
            # The camera is 0.7-5 m from the speaker's centre (0.7 m in the murkiest water,
            # render.camera.NEAREST_M), so its near side can be 0.4 m away.
            assert 0.3 < np.median(robot_depth) < 10.0
    # SHA256SUMS: every clip file (video, ground truth, layers), sha256sum's format, sorted.
    listing = (reference / "SHA256SUMS").read_text().splitlines()
    names = [line.split("  ", 1)[1] for line in listing]
    assert names == sorted(names) and len(names) == 4 * 3
    clip_files = [*reference.glob("*/*/*.mp4"), *reference.glob("*/*.npz")]
    assert set(names) == {p.relative_to(reference).as_posix() for p in clip_files}
    for line in listing:
        digest, name = line.split("  ", 1)
        assert digest == hashlib.sha256((reference / name).read_bytes()).hexdigest()
    report = validate_dataset(reference)
    assert report.ok, report.problems
    assert report.clips == 4 and report.frames == 4 * TINY_FRAMES and report.checksummed == 12
    assert not report.warnings


def test_killed_run_resumed_equals_uninterrupted(reference, tmp_path):
    """SIGKILL the whole run (parent and workers) after its first clip lands, then resume."""
    out = tmp_path / "killed"
    script = (
        "import sys, json; from aqua_sim.dataset import generate_dataset; "
        "generate_dataset(sys.argv[1], progress=False, workers=1, conditions=json.loads("
        "sys.argv[2]), **json.loads(sys.argv[3]))"
    )
    tiny = dict(TINY, size=list(TINY["size"]), layers=list(TINY["layers"]))
    proc = subprocess.Popen(
        [sys.executable, "-c", script, str(out), json.dumps(_tiny_conditions()), json.dumps(tiny)],
        cwd=REPO,
        start_new_session=True,
        stderr=subprocess.PIPE,
    )
    metadata = [out / "train" / "metadata.jsonl", out / "test" / "metadata.jsonl"]
    deadline = time.monotonic() + 240
    try:
        while not any(p.exists() and p.stat().st_size for p in metadata):
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no clip finished in time"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    listed = sum(len(p.read_text().splitlines()) for p in metadata if p.exists())
    assert 1 <= listed < 4
    assert not (out / "SHA256SUMS").exists()  # written only once every clip is in
    # Whatever the kill interrupted, nothing named like a finished file is half-written.
    from aqua_sim.dataset import video

    for mp4 in out.rglob("*.mp4"):
        assert video.count_frames(mp4, decode=True) == TINY_FRAMES
    for npz in out.rglob("*.npz"):
        np.load(npz)["t" if npz.parent.name == "ground_truth" else "mask_bits"]

    report = dataset.generate_dataset(
        out, conditions=_tiny_conditions(), workers=2, progress=False, **TINY
    )
    assert report.ok and report.already_done == listed and report.made == 4 - listed
    assert not list(out.rglob(".*.tmp"))
    assert _tree(out) == _tree(reference)


def test_the_worker_count_does_not_change_the_output(reference, tmp_path):
    report = dataset.generate_dataset(
        tmp_path / "one", conditions=_tiny_conditions(), workers=1, progress=False, **TINY
    )
    assert report.ok and report.workers == 1
    assert _tree(tmp_path / "one") == _tree(reference)  # reference: 2 workers


def test_rerun_skips_finished_clips_and_changes_nothing(reference):
    before = _tree(reference)
    report = dataset.generate_dataset(
        reference, conditions=_tiny_conditions(), workers=2, progress=False, **TINY
    )
    assert report.ok and report.made == 0 and report.already_done == 4
    assert _tree(reference) == before


def test_an_out_made_with_another_config_is_refused(reference):
    before = _tree(reference)
    with pytest.raises(dataset.DatasetError, match="different config.*seed.*--overwrite"):
        dataset.generate_dataset(
            reference, conditions=_tiny_conditions(), progress=False, **dict(TINY, seed=4)
        )
    assert _tree(reference) == before


def test_a_smaller_dataset_is_extended_into_the_one_made_in_one_go(reference, tmp_path):
    """One message in the train condition, then both messages in both: the first clip is kept,
    the label ids are the message files' class indices throughout, and the bytes equal an
    uninterrupted run of the larger set (the reference)."""
    from aqua_sim.sim.gestures import load_gestures

    out = tmp_path / "grown"
    small = dataset.generate_dataset(
        out,
        conditions=_tiny_conditions()[:1],
        workers=1,
        progress=False,
        **dict(TINY, gestures=["u_turn"]),
    )
    assert small.ok and small.made == 1
    (record,) = [
        json.loads(line) for line in (out / "train/metadata.jsonl").read_text().splitlines()
    ]
    assert record["label_id"] == load_gestures()["u_turn"].index - 1  # not renumbered
    assert (out / "classInd.txt").read_text() == (reference / "classInd.txt").read_text()
    kept = out / "train" / record["file_name"]
    kept_inode = kept.stat().st_ino

    report = dataset.generate_dataset(
        out, conditions=_tiny_conditions(), workers=2, progress=False, **TINY
    )
    assert report.ok and report.already_done == 1 and report.made == 3
    assert kept.stat().st_ino == kept_inode  # kept, not made again
    assert _tree(out) == _tree(reference)


def test_a_rerun_that_leaves_clips_out_or_changes_a_setting_is_refused(reference):
    before = _tree(reference)
    with pytest.raises(
        dataset.DatasetError,
        match=r"messages \(this run leaves out u_turn\).*may only add.*--overwrite.*another --out",
    ):
        dataset.generate_dataset(
            reference,
            conditions=_tiny_conditions(),
            progress=False,
            **dict(TINY, gestures=["battery_low"]),
        )
    with pytest.raises(dataset.DatasetError, match=r"differs in: width; conditions \(this run"):
        dataset.generate_dataset(
            reference,
            conditions=_tiny_conditions()[:1],
            progress=False,
            **dict(TINY, gestures=["battery_low", "u_turn", "yes"], size=(80, 48)),
        )
    assert _tree(reference) == before


def test_what_an_extension_may_change():
    from aqua_sim.dataset.outdir import extension_problems

    old = {
        "seed": 0,
        "width": 64,
        "messages": {"yes": "d1"},
        "conditions": {"pool": {"a": 1}},
        "random_conditions": 1,
        "instances": 1,
    }
    grown = dict(
        old,
        messages={"yes": "d1", "no": "d2"},
        conditions={"pool": {"a": 1}, "lake": {"b": 2}},
        random_conditions=2,
        instances=3,
    )
    assert extension_problems(old, old) == [] and extension_problems(old, grown) == []
    assert extension_problems(old, dict(grown, seed=1)) == ["seed"]
    assert extension_problems(old, dict(grown, messages={"yes": "d9"})) == [
        "messages (the message file of yes changed)"
    ]
    assert extension_problems(old, dict(grown, instances=0, random_conditions=0)) == [
        "random_conditions (1 in OUT, 0 now)",
        "instances (1 in OUT, 0 now)",
    ]
    assert extension_problems(old, dict(grown, robot_colour="per-clip")) == ["robot_colour"]


def test_robot_colour_per_clip_changes_the_pixels_only(tmp_path):
    """Per clip, a drawn colour equal to the condition's gives the same bytes as without the
    setting, another colour changes the video but not the motion or the camera."""
    from aqua_sim.conditions import load_conditions

    condition = load_conditions()[_tiny_conditions()[0]]

    def same(seed, k):
        return dataset.drawn_robot_colour(seed, "yes", condition.id, k) == condition.robot.colour

    seed = next(s for s in range(1000) if same(s, 0) and not same(s, 1))
    kwargs = dict(TINY, gestures=["yes"], conditions=[condition.id], instances=2, seed=seed)
    kwargs.pop("layers")
    plain, drawn = tmp_path / "plain", tmp_path / "drawn"
    assert dataset.generate_dataset(plain, workers=1, progress=False, **kwargs).ok
    assert dataset.generate_dataset(
        drawn, workers=1, progress=False, robot_colour="per-clip", **kwargs
    ).ok
    a, b = _tree(plain), _tree(drawn)
    for k in (0, 1):
        name = f"YES__{condition.id}__{k:02d}"
        # Motion and camera are the same; how visible the robot is depends on its colour.
        truth_a, truth_b = (
            np.load(plain / "ground_truth" / f"{name}.npz"),
            np.load(drawn / "ground_truth" / f"{name}.npz"),
        )
        assert set(truth_a.files) == set(truth_b.files)
        for key in truth_a.files:
            if not key.startswith("robot_"):
                assert np.array_equal(truth_a[key], truth_b[key]), key
        assert (a[f"ground_truth/{name}.npz"] == b[f"ground_truth/{name}.npz"]) == (k == 0)
        videos = [p for p in a if p.endswith(f"/{name}.mp4")]
        assert len(videos) == 1
        assert (a[videos[0]] == b[videos[0]]) == (k == 0)
    records = [json.loads(line) for line in b["train/metadata.jsonl"].decode().splitlines()]
    assert [r["robot_colour"] for r in records] == [
        dataset.drawn_robot_colour(seed, "yes", condition.id, k) for k in (0, 1)
    ]
    assert "robot_colour" not in a["train/metadata.jsonl"].decode()
    assert json.loads(b["dataset.json"])["config"]["robot_colour"] == "per-clip"
    assert "robot_colour" not in json.loads(a["dataset.json"])["config"]
    with pytest.raises(dataset.DatasetError, match="different config.*robot_colour"):
        dataset.generate_dataset(plain, progress=False, robot_colour="per-clip", **kwargs)


def test_overwrite_starts_again(reference, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference, out)
    (out / "mine.txt").write_text("not the generator's")
    report = dataset.generate_dataset(
        out,
        conditions=_tiny_conditions()[:1],
        workers=1,
        progress=False,
        overwrite=True,
        **dict(TINY, gestures=["u_turn"], layers=()),
    )
    assert report.ok and report.made == 1
    assert not (out / "test").exists() and not (out / "layers").exists()
    assert len((out / "train" / "metadata.jsonl").read_text().splitlines()) == 1
    assert (out / "mine.txt").exists()  # only the generator's own entries are removed


def test_validate_finds_broken_files(reference, tmp_path):
    import shutil

    from aqua_sim.dataset.tools import validate_dataset

    out = tmp_path / "broken"
    shutil.copytree(reference, out)
    mp4 = sorted((out / "train").rglob("*.mp4"))[0]
    mp4.write_bytes(mp4.read_bytes()[: mp4.stat().st_size // 2])
    meta = out / "test" / "metadata.jsonl"
    lines = meta.read_text().splitlines()
    record = json.loads(lines[0])
    record["label_id"] = 5
    meta.write_text(json.dumps(record) + "\n")  # one record dropped, the other mislabelled
    truth = out / "ground_truth" / f"{record['clip_id']}.npz"
    arrays = dict(np.load(truth))
    del arrays["bbox_xyxy"]
    arrays["t"] = arrays["t"][:-1]
    files.write_npz(truth, arrays)  # a key lost, a row short
    report = validate_dataset(out)
    text = "\n".join(report.problems)
    assert not report.ok
    assert mp4.name in text
    assert "test: 1 of 2 clips" in text
    assert "disagree with classInd.txt" in text
    assert "annotations/test.txt does not match" in text
    assert "is not in metadata.jsonl" in text  # the dropped clip's video is still there
    assert f"ground_truth/{truth.name}: no 'bbox_xyxy'" in text
    assert f"ground_truth/{truth.name}: t has {len(arrays['t'])} rows" in text


def test_validate_checks_every_file_against_sha256sums(reference, tmp_path):
    import shutil

    from aqua_sim.dataset.tools import validate_dataset

    out = tmp_path / "edited"
    shutil.copytree(reference, out)
    truth = sorted((out / "ground_truth").glob("*.npz"))
    truth[0].unlink()  # listed, now missing
    lines = (out / "SHA256SUMS").read_text().splitlines()
    unlisted = next(line for line in lines if line.endswith(".mp4")).split("  ", 1)[1]
    changed = next(line for line in lines if "layers/" in line).split("  ", 1)[1]
    edited = [
        ("0" * 64 + "  " + changed) if line.endswith(changed) else line
        for line in lines
        if not line.endswith(unlisted)
    ]
    (out / "SHA256SUMS").write_text("\n".join(edited) + "\n")
    text = "\n".join(validate_dataset(out, decode=False).problems)
    assert f"ground_truth/{truth[0].name}: listed in SHA256SUMS but missing" in text
    assert f"{unlisted}: not listed in SHA256SUMS" in text
    assert f"{changed}: its SHA-256 differs from SHA256SUMS" in text
    (out / "SHA256SUMS").write_text("not a listing\n")
    assert "SHA256SUMS: line 1 is not" in "\n".join(validate_dataset(out, decode=False).problems)
    (out / "SHA256SUMS").unlink()
    shutil.copy(reference / "ground_truth" / truth[0].name, truth[0])
    report = validate_dataset(out, decode=False)
    assert report.ok and report.checksummed == 0
    assert any("no SHA256SUMS" in w for w in report.warnings)


def test_export_to_frame_folders(reference, tmp_path):
    import cv2

    from aqua_sim.dataset.tools import export_frames

    dest = tmp_path / "frames"
    assert export_frames(reference, dest) == (4, 4)
    assert export_frames(reference, dest) == (0, 4)  # resumable: finished clips are kept
    train = (dest / "settings" / "rrcomm" / "train_split1.txt").read_text().splitlines()
    val = (dest / "settings" / "rrcomm" / "val_split1.txt").read_text().splitlines()
    assert len(train) == 2 and len(val) == 2
    assert (dest / "settings" / "rrcomm" / "val_rgb_split1.txt").read_text().splitlines() == val
    for line in train + val:
        clip, count, label = line.split()
        assert int(count) == TINY_FRAMES and 0 <= int(label) < len(load_gestures())
        jpgs = sorted((dest / "rrcomm_frames" / clip).iterdir())
        assert [p.name for p in jpgs] == [f"img_{i:05d}.jpg" for i in range(1, TINY_FRAMES + 1)]
        assert cv2.imread(str(jpgs[0])).shape == (48, 64, 3)


def test_preview_is_seeded_and_makes_a_contact_sheet(tmp_path):
    import cv2

    from aqua_sim.dataset import video
    from aqua_sim.dataset.tools import preview_clip

    condition = _tiny_conditions()[0]
    kwargs = dict(condition=condition, size=(48, 32), fps=10.0)
    a = preview_clip("yes", out_dir=tmp_path / "a", seed=0, **kwargs)
    b = preview_clip("yes", out_dir=tmp_path / "b", seed=0, **kwargs)
    c = preview_clip("yes", out_dir=tmp_path / "c", seed=1, **kwargs)
    assert a["video"].read_bytes() == b["video"].read_bytes()
    assert a["video"].read_bytes() != c["video"].read_bytes()
    frames_a, frames_c = video.read_frames(a["video"]), video.read_frames(c["video"])
    assert frames_a.shape[1:] == (32, 48, 3)
    if frames_a.shape == frames_c.shape:
        assert np.abs(frames_a.astype(int) - frames_c.astype(int)).mean() > 0.5
    sheet = cv2.imread(str(a["sheet"]))
    assert sheet is not None and sheet.shape[1] == 4 * (48 + 2)


def test_a_failing_clip_is_reported_and_the_others_are_made(tmp_path, monkeypatch, capsys):
    from aqua_sim.cli import main
    from aqua_sim.dataset.worker import FAULT_ENV

    train_id = _tiny_conditions()[0]
    failing = f"YES__{train_id}__00"
    monkeypatch.setenv(FAULT_ENV, failing)
    argv = [
        "generate",
        "--out",
        str(tmp_path),
        "--gestures",
        "yes,no",
        "--conditions",
        train_id,
        "--size",
        "48x32",
        "--fps",
        "5",
        "--workers",
        "2",
    ]
    assert main(argv) == 1
    captured = capsys.readouterr()
    assert f"FAILED YES in {train_id} ({failing}): RuntimeError: fault injected" in captured.out
    assert "1 of 2 clips" in captured.out
    records = (tmp_path / "train" / "metadata.jsonl").read_text().splitlines()
    assert [json.loads(r)["label"] for r in records] == ["NO"]
    assert not list(tmp_path.rglob(f"{failing}*"))  # nothing of the failed clip is left
    assert not (tmp_path / "SHA256SUMS").exists()  # the dataset is not complete
    monkeypatch.delenv(FAULT_ENV)
    assert main(argv) == 0  # the rerun makes only the missing clip
    assert "2 of 2 clips" in capsys.readouterr().out
    assert len((tmp_path / "SHA256SUMS").read_text().splitlines()) == 2 * 2
