"""The GPU path, run on a CPU: mixed-precision training (float16 with a gradient scaler, as on
GPUs without bfloat16; bfloat16 without one, as on newer GPUs) and the 10-crop protocol under
autocast, for the tiny variant through the whole trainer and for the paper's two models."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from aqua_sim.rrcommnet import evaluate as reval
from aqua_sim.rrcommnet import runtime
from aqua_sim.rrcommnet.epoch import train_one_epoch
from aqua_sim.rrcommnet.model import build_rrcommnet, get_config
from aqua_sim.rrcommnet.train import TrainOptions, load_checkpoint, train

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]

CPU = torch.device("cpu")


def test_float16_training_keeps_its_gradient_scaler_across_a_resume(
    dataset_root, tmp_path, monkeypatch
):
    """What CUDA's autocast_dtype picks on a GPU without bfloat16 (float16, so a GradScaler),
    forced here on the CPU: the scaler's state is saved and a resumed run equals a straight one."""
    monkeypatch.setattr(runtime, "autocast_dtype", lambda device, cpu_bf16: torch.float16)

    def options(out, **more):
        values = dict(data=str(dataset_root), out=str(out), model="rrcommnet-tiny", epochs=3,
                      batch_size=3, lr=3e-3, val="none", workers=0, progress=False)  # fmt: skip
        return TrainOptions(**{**values, **more})

    train(options(tmp_path / "resumed", stop_after=1))
    first = load_checkpoint(tmp_path / "resumed" / "last.pt")
    assert first["scaler"] is not None and first["scaler"]["scale"] > 0
    train(options(tmp_path / "resumed", resume=True))
    summary = train(options(tmp_path / "straight"))
    a = load_checkpoint(tmp_path / "resumed" / "last.pt")
    b = load_checkpoint(tmp_path / "straight" / "last.pt")
    assert a["scaler"] == b["scaler"]
    assert all(torch.equal(a["model"][k], b["model"][k]) for k in a["model"])
    assert all(v.dtype != torch.float16 for v in a["model"].values())  # weights stay float32
    assert all(np.isfinite(h["train_loss"]) for h in summary["history"])


@pytest.mark.parametrize("name", ["rrcommnet", "rrcommnet-skip"])
def test_the_papers_models_train_and_score_ten_crops_under_autocast(name):
    """One bfloat16 autocast training step and the 10-crop protocol of one clip, at 8 frames
    and 48 px instead of 64 and 112 (benchmarks/gpu_check.sh times the full size)."""
    torch.manual_seed(0)
    config = get_config(name, num_classes=15, num_frames=8, crop_px=48)
    model = build_rrcommnet(config=config)
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4)
    scaler = torch.amp.GradScaler("cpu", enabled=False)
    clips = torch.randn(2, 8, 3, 48, 48)
    before = model.head.classifier.weight.detach().clone()
    stats = train_one_epoch(
        model, [(clips, torch.tensor([0, 3]))], optimizer,
        torch.optim.lr_scheduler.LambdaLR(optimizer, lambda step: 1.0),
        device=CPU, amp_dtype=torch.bfloat16, scaler=scaler, accum_steps=1, progress=False,
        epoch=1,
    )  # fmt: skip
    assert np.isfinite(stats["train_loss"]) and stats["optimizer_steps"] == 1
    assert not torch.equal(model.head.classifier.weight, before)

    window = config.window_frames  # 8 frames, or 8 every other frame of 16 for -skip
    frames = torch.randint(0, 256, (2 * window, 55, 55, 3), dtype=torch.uint8)
    probs, seconds, windows = reval.predict_frames(
        model, frames, classes=[f"m{i}" for i in range(15)], device=CPU, amp_dtype=torch.bfloat16
    )
    assert windows == 2 and seconds > 0
    assert probs.dtype == torch.float32 and torch.isclose(probs.sum(), torch.tensor(1.0))


def test_the_gpu_check_runs_its_dry_run_on_a_cpu():
    """benchmarks/gpu_check.py --tiny: every part runs (its figures mean nothing here)."""
    repo = Path(__file__).resolve().parents[1]
    path = os.pathsep.join([str(repo), os.environ.get("PYTHONPATH", "")])
    env = dict(os.environ, PYTHONPATH=path, OMP_NUM_THREADS="1")  # one thread: a busy machine
    done = subprocess.run(
        [sys.executable, str(repo / "benchmarks" / "gpu_check.py"), "--tiny", "--device", "cpu"],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    out = done.stdout
    assert "GL alone" in out and "end to end: 1 clip(s)" in out
    for name in ("rrcommnet", "rrcommnet-skip"):
        assert f"{name}: " in out and "10-crop inference of one chunk" in out
