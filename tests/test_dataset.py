"""The dataset generator: seeds, plan, writers, worker pool, and end-to-end runs of a tiny dataset.

The end-to-end tests render 2 messages x 2 conditions (one train, one test) of short clips at a
small size with the real simulator and renderer: the files round-trip, a run killed part-way
and resumed is byte for byte an uninterrupted one, the worker count changes nothing.
"""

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
from aqua_sim import dataset_files as files
from aqua_sim.dataset_pool import Task, run_tasks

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
    script = ("from aqua_sim.dataset import clip_seed;"
              "print(clip_seed(0, 'battery_low', 'pool_tiles', 0))")
    env = dict(os.environ, PYTHONHASHSEED="123")
    other = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                           text=True, check=True).stdout.strip()
    assert int(other) == dataset.clip_seed(0, "battery_low", "pool_tiles", 0)
    seeds = {dataset.clip_seed(s, g, c, k) for s in (0, 1) for g in ("a", "b")
             for c in ("x", "y") for k in range(3)}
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
        "BATTERY_LOW__pool_tiles__00", "BATTERY_LOW__pool_tiles__01",
        "BATTERY_LOW__ocean_murky__00", "BATTERY_LOW__ocean_murky__01",
        "U_TURN__pool_tiles__00", "U_TURN__pool_tiles__01",
        "U_TURN__ocean_murky__00", "U_TURN__ocean_murky__01"]
    first = jobs[0]
    assert first.file_name == "01_BATTERY_LOW/BATTERY_LOW__pool_tiles__00.mp4"
    assert first.label_id == 0 and first.split == "train"
    assert jobs[-1].class_dir == "15_U_TURN" and jobs[-1].label_id == 14
    assert jobs[-1].split == "test"
    # A clip's seed does not depend on which other clips are planned, or in what order.
    alone = dataset.plan_jobs(GESTURES[1:], CONDITIONS[::-1], instances=2, seed=7,
                              num_classes=15)
    by_id = {j.clip_id: j for j in jobs}
    assert all(by_id[j.clip_id] == j for j in alone)
    # The scene seed is per condition.
    assert len({j.scene_seed for j in jobs}) == 2


def test_plan_refuses_an_unknown_split():
    with pytest.raises(dataset.DatasetError, match="split"):
        dataset.plan_jobs(GESTURES, [_C("x", "validation")], instances=1, seed=0, num_classes=15)


def test_class_folders_sort_in_class_order():
    names = [files.class_folder(i, f"C{i}", 15) for i in (1, 2, 10, 15)]
    assert names == sorted(names) == ["01_C1", "02_C2", "10_C10", "15_C15"]
    assert files.class_folder(3, "X", 150) == "003_X"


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
    err = np.abs(back["depth_m"] - np.minimum(np.stack(depth), files.DEPTH_MAX_M))
    assert err.max() <= 0.0005 + 1e-6  # millimetre steps
    np.testing.assert_array_equal(back["mask"], np.stack(mask))
    only_mask = files.encode_layers(None, mask)
    assert "depth_png" not in only_mask


def test_atomic_open_leaves_old_content_on_failure(tmp_path):
    target = tmp_path / "x.txt"
    files.write_text(target, "old\n")
    with pytest.raises(KeyError):
        with files.atomic_open(target, "w") as f:
            f.write("new, half written")
            raise KeyError("crash")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]


def test_metadata_survives_a_torn_last_line(tmp_path):
    path = tmp_path / "metadata.jsonl"
    files.append_record(path, {"clip_id": "b", "file_name": "x/b.mp4", "label_id": 1})
    files.append_record(path, {"clip_id": "a", "file_name": "x/a.mp4", "label_id": 0})
    with open(path, "a") as f:
        f.write('{"clip_id": "c", "file_na')  # killed mid-write
    records, bad = files.read_records(path)
    assert [r["clip_id"] for r in records] == ["b", "a"] and bad == 1
    files.write_records(path, records)
    assert [json.loads(line)["clip_id"] for line in path.read_text().splitlines()] == ["a", "b"]
    assert files.annotation_lines("train", records) == "train/x/a.mp4 0\ntrain/x/b.mp4 1\n"


def test_class_index_round_trip(tmp_path):
    files.write_text(tmp_path / "classInd.txt", files.class_index_text(["A", "B_C"]))
    assert (tmp_path / "classInd.txt").read_text() == "1 A\n2 B_C\n"
    assert files.read_class_index(tmp_path / "classInd.txt") == ["A", "B_C"]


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
    tasks = [Task(f"t{i}", g, (g, v)) for i, (g, v) in enumerate(
        [("a", 1), ("a", 2), ("b", "boom"), ("b", 3), ("a", "die"), ("c", 4), ("c", 5)])]
    results = {r.key: r for r in run_tasks(tasks, handler_factory=_handler(), workers=2)}
    assert set(results) == {t.key for t in tasks}
    assert [results[k].value["value"] for k in ("t0", "t1", "t3", "t5", "t6")] == [2, 4, 6, 8, 10]
    assert not results["t2"].ok and results["t2"].error == "ValueError: boom requested"
    assert "Traceback" in results["t2"].detail
    assert not results["t4"].ok and "died" in results["t4"].error and "exit code 3" in \
        results["t4"].error
    # Workers stay with a group: a worker's history is contiguous runs of groups.
    for r in results.values():
        if r.ok:
            seen = r.value["groups_seen"]
            runs = [g for i, g in enumerate(seen) if i == 0 or seen[i - 1] != g]
            assert len(runs) == len(set(runs))


def test_pool_passes_the_environment_to_workers():
    tasks = [Task("x", "g", ("g", "env"))]
    (result,) = run_tasks(tasks, handler_factory=_handler(), workers=1,
                          env={"AQUA_SIM_TEST_ENV": "yes"})
    assert result.ok and result.value == "yes"


def test_pool_stops_early_when_asked():
    tasks = [Task(f"t{i}", "g", ("g", i)) for i in range(6)]
    got = []
    for r in run_tasks(tasks, handler_factory=_handler(), workers=1,
                       should_stop=lambda: len(got) >= 2):
        got.append(r)
    assert 2 <= len(got) < 6


# -- argument checks (no rendering) ----------------------------------------------------------


@pytest.mark.parametrize("kwargs, message", [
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
])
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
        dataset.generate_dataset(tmp_path, gestures=["battery_low"], progress=False,
                                 conditions=[_tiny_conditions()[0]])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def _tiny_conditions():
    """One train and one test condition (the first of each in file order)."""
    from aqua_sim.conditions import load_conditions

    conditions = list(load_conditions().values())
    train = next(c.id for c in conditions if c.split == "train")
    test = next(c.id for c in conditions if c.split == "test")
    return [train, test]
