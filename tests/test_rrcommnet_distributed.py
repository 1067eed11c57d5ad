"""Training on several processes: the epoch's shards, torchrun's environment, and a real
two-process gloo run on the tiny generated set (stopped, resumed, then scored by one process)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import distributed
from aqua_sim.rrcommnet.checkpoint import bare_state_dict, load_checkpoint, model_from_checkpoint
from aqua_sim.rrcommnet.epoch import validate
from aqua_sim.rrcommnet.train import TrainOptions, train

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("size", [6, 7, 1])
@pytest.mark.parametrize("num_shards", [2, 3])
def test_shards_split_the_single_process_order(size, num_shards):
    whole = rdata.EpochSampler(size, seed=4)
    shards = [
        rdata.EpochSampler(size, seed=4, shard=k, num_shards=num_shards) for k in range(num_shards)
    ]
    for epoch in (1, 2):
        whole.set_epoch(epoch)
        order = [i for _, i in whole]
        keys = []
        for shard in shards:
            shard.set_epoch(epoch)
            keys.append([key for key in shard])
        assert len({len(k) for k in keys}) == 1  # as many steps on every process
        assert all(e == epoch for k in keys for e, _ in k)
        # Dealt out from the single process's order, padded with its first keys.
        dealt = [k[j][1] for j in range(len(keys[0])) for k in keys]
        assert dealt[:size] == order and dealt[size:] == (order * num_shards)[: len(dealt) - size]
        if size % num_shards == 0:
            assert sum(len(k) for k in keys) == size
            assert not set(map(tuple, keys[0])) & set(map(tuple, keys[1]))
    with pytest.raises(ValueError, match="shard 2 of 2"):
        rdata.EpochSampler(4, seed=0, shard=2, num_shards=2)


def test_torchrun_environment_is_read_and_checked():
    assert distributed.from_environment({}) == distributed.Processes()
    env = {"RANK": "3", "WORLD_SIZE": "4", "LOCAL_RANK": "1", "LOCAL_WORLD_SIZE": "2"}
    processes = distributed.from_environment(env)
    assert (processes.rank, processes.world_size, processes.local_rank) == (3, 4, 1)
    assert processes.distributed and not processes.is_main
    with pytest.raises(ValueError, match="inconsistent"):
        distributed.from_environment({**env, "RANK": "4"})
    with pytest.raises(ValueError, match="not whole numbers"):
        distributed.from_environment({**env, "RANK": "x"})


def test_a_batch_that_does_not_split_over_the_processes_is_refused(tmp_path, monkeypatch):
    for name, value in {"RANK": "0", "WORLD_SIZE": "2", "LOCAL_RANK": "0"}.items():
        monkeypatch.setenv(name, value)
    options = TrainOptions(data=str(tmp_path), out=str(tmp_path / "r"), batch_size=3)
    with pytest.raises(ValueError, match=r"--batch 3 .* all 2 processes .* multiple of 2"):
        train(options)


def test_a_wrapped_state_dict_loads_into_the_bare_network():
    state = {"module.a": torch.zeros(1), "module.b.c": torch.ones(2)}
    assert list(bare_state_dict(state)) == ["a", "b.c"]
    assert bare_state_dict({"a": 1, "module.b": 2}) == {"a": 1, "module.b": 2}  # not a wrapper's


def _with_a_test_split(root: Path, dest: Path) -> Path:
    """A copy of the tiny dataset (training clips only) whose clips are its test split too."""
    shutil.copytree(root, dest)
    shutil.copytree(dest / "train", dest / "test")
    meta = dest / "test" / "metadata.jsonl"
    lines = [json.loads(line) for line in meta.read_text().splitlines()]
    meta.write_text("".join(json.dumps({**line, "split": "test"}) + "\n" for line in lines))
    train_list = (dest / "annotations" / "train.txt").read_text()
    (dest / "annotations" / "test.txt").write_text(train_list.replace("train/", "test/"))
    return dest


def _torchrun(args, *, sample_log: Path) -> subprocess.CompletedProcess:
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
        OMP_NUM_THREADS="1",
        **{distributed.SAMPLE_LOG_ENV: str(sample_log)},
    )
    command = [sys.executable, "-m", "torch.distributed.run", "--standalone"]
    command += ["--nproc-per-node", "2", "-m", "aqua_sim.cli", "train", *args]
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done


@pytest.mark.slow
def test_two_gloo_processes_train_resume_and_leave_a_checkpoint_one_process_scores(
    dataset_root, tmp_path, capsys
):
    from aqua_sim.cli import main

    out, log = tmp_path / "run", tmp_path / "samples"
    data = _with_a_test_split(dataset_root, tmp_path / "data")
    train_args = ["--data", str(data), "--out", str(out), "--model", "rrcommnet-tiny",
                  "--epochs", "24", "--batch", "2", "--lr", "1e-2", "--val", "test",
                  "--workers", "0", "--no-progress"]  # fmt: skip
    first = _torchrun([*train_args, "--stop-after", "12"], sample_log=log)
    assert "2 processes on cpu (each batch of 2: 1 per process)" in first.stderr
    assert first.stdout.count("12 epochs") == 1  # rank 0 alone reports
    assert load_checkpoint(out / "last.pt")["epoch"] == 12
    _torchrun([*train_args, "--resume"], sample_log=log)

    # Each rank trained on its own half of every epoch, and the halves make the epoch.
    train_clips = len(rdata.open_dataset(data).split("train"))
    assert train_clips % 2 == 0
    seen = {}
    for rank in (0, 1):
        for line in (log / f"samples-rank{rank}.jsonl").read_text().splitlines():
            entry = json.loads(line)
            seen[(entry["epoch"], rank)] = entry["indices"]
    assert sorted({epoch for epoch, _ in seen}) == list(range(1, 25))
    for epoch in range(1, 25):
        zero, one = seen[(epoch, 0)], seen[(epoch, 1)]
        assert len(zero) == len(one) == train_clips // 2
        assert not set(zero) & set(one) and sorted(zero + one) == list(range(train_clips))

    # One metrics line per epoch, written by rank 0 alone, and the loss fell.
    lines = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert [x["epoch"] for x in lines] == list(range(1, 25))
    losses = [x["train_loss"] for x in lines]
    assert sum(losses[-3:]) < 0.8 * sum(losses[:3]), losses
    assert not list(out.glob(".*.tmp"))

    # The checkpoint is the bare network's: it loads, evaluates and predicts in one process,
    # and one process validates it as the two did together when they saved it.
    ckpt = load_checkpoint(out / "last.pt")
    assert not any(k.startswith("module.") for k in ckpt["model"])
    model, _ = model_from_checkpoint(ckpt)
    records = rdata.open_dataset(data).split("test")

    def alone(model) -> float:
        cpu = torch.device("cpu")
        return validate(model, records, config=model.config, device=cpu, amp_dtype=None, workers=0)

    assert alone(model) == lines[-1]["val_accuracy"]
    # best.pt is the first epoch of the best validation accuracy (on the tiny set the tiny
    # model may never beat its first epoch: it did not on an AMD EPYC Zen 5).
    best = max(lines, key=lambda x: x["val_accuracy"])
    best_ckpt = load_checkpoint(out / "best.pt")
    assert best_ckpt["epoch"] == best["epoch"]
    assert alone(model_from_checkpoint(best_ckpt)[0]) == best["val_accuracy"]
    capsys.readouterr()
    code = main(["evaluate", "--checkpoint", str(out / "last.pt"), "--data", str(data),
                 "--split", "train", "--out", str(tmp_path / "eval"), "--no-progress",
                 "--threads", "1"])  # fmt: skip
    assert code == 0 and (tmp_path / "eval" / "run" / "metrics.json").is_file()
    capsys.readouterr()
    clip = next((data / "test").rglob("*.mp4"))
    assert main(["predict", str(clip), "--checkpoint", str(out / "best.pt")]) == 0
    assert capsys.readouterr().out.split()[0] in ckpt["class_names"]
