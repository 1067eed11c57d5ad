"""RRCommNet's training loop: it learns, it resumes exactly, and it never leaves a torn file."""

from __future__ import annotations

import json
import platform
from pathlib import Path

import pytest
import torch

from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import epoch as repoch
from aqua_sim.rrcommnet import run_data, runtime
from aqua_sim.rrcommnet import train as rtrain
from aqua_sim.rrcommnet.model import build_rrcommnet, get_config
from aqua_sim.rrcommnet.train import TrainOptions, load_checkpoint, model_from_checkpoint, train

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]

CPU = torch.device("cpu")


def _options(data, out, **overrides) -> TrainOptions:
    values = dict(
        data=str(data),
        out=str(out),
        model="rrcommnet-tiny",
        epochs=4,
        batch_size=3,
        lr=3e-3,
        val="none",
        workers=0,
        progress=False,
    )
    return TrainOptions(**{**values, **overrides})


def _train_accuracy(model, dataset_root) -> float:
    records = rdata.open_dataset(dataset_root).split("train")
    return repoch.validate(
        model, records, config=model.config, device=CPU, amp_dtype=None, workers=0
    )


def test_tiny_variant_overfits_three_generated_messages(dataset_root, tmp_path):
    classes = rdata.open_dataset(dataset_root).classes
    torch.manual_seed(0)
    untrained = build_rrcommnet(config=get_config("rrcommnet-tiny", num_classes=len(classes)))
    assert _train_accuracy(untrained.eval(), dataset_root) < 1.0
    # 90 epochs of 2 batches: 180 optimizer steps (the CPU defaults: channels-last, float32),
    # with the full augmentation (random windows, multi-scale crops, flips).
    summary = train(_options(dataset_root, tmp_path / "run", epochs=90))
    assert summary["epochs_done"] == 90
    model, names = model_from_checkpoint(load_checkpoint(tmp_path / "run" / "last.pt"))
    assert names == list(classes)
    assert _train_accuracy(model, dataset_root) == 1.0
    losses = [h["train_loss"] for h in summary["history"]]
    assert sum(losses[-10:]) < 0.5 * sum(losses[:10])


def _tensors_equal(a, b) -> bool:
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and torch.equal(a, b)
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_tensors_equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_tensors_equal(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def test_stopped_and_resumed_run_equals_an_uninterrupted_one(dataset_root, tmp_path):
    resumed, straight = tmp_path / "resumed", tmp_path / "straight"
    train(_options(dataset_root, resumed, stop_after=2))  # as if killed after epoch 2
    assert load_checkpoint(resumed / "last.pt")["epoch"] == 2
    # Resume with another number of workers, and decoded frames cached: the result must not
    # depend on either. No --epochs: a bare resume keeps the run's own 4.
    train(_options(dataset_root, resumed, resume=True, workers=1, epochs=None))
    train(_options(dataset_root, straight, workers=0, cache_frames=True))
    a, b = load_checkpoint(resumed / "last.pt"), load_checkpoint(straight / "last.pt")
    assert a["epoch"] == b["epoch"] == 4
    assert _tensors_equal(a["model"], b["model"])
    assert _tensors_equal(a["optimizer"], b["optimizer"])
    assert a["scheduler"] == b["scheduler"]
    drop = ("compute_time_s", "epoch_time_s", "clips_per_s")
    strip = [{k: v for k, v in h.items() if k not in drop} for h in a["history"]]
    assert strip == [{k: v for k, v in h.items() if k not in drop} for h in b["history"]]
    lines = [json.loads(x) for x in (resumed / "metrics.jsonl").read_text().splitlines()]
    assert [x["epoch"] for x in lines] == [1, 2, 3, 4]  # one line per epoch, none repeated


def test_checkpoint_contents(dataset_root, tmp_path):
    train(_options(dataset_root, tmp_path / "r", epochs=1, accum_steps=2))
    ckpt = load_checkpoint(tmp_path / "r" / "last.pt")
    for key in ("model", "optimizer", "scheduler", "epoch", "config", "class_names", "options"):
        assert key in ckpt
    assert ckpt["class_names"] == list(rdata.open_dataset(dataset_root).classes)
    assert ckpt["history"][0]["optimizer_steps"] == 1  # 2 batches of 3, accumulated
    assert ckpt["scheduler"]["last_epoch"] == 1
    best = load_checkpoint(tmp_path / "r" / "best.pt")
    assert "optimizer" not in best and _tensors_equal(best["model"], ckpt["model"])
    assert not list((tmp_path / "r").glob(".*.tmp"))


def test_bfloat16_autocast_trains_where_asked(dataset_root, tmp_path):
    """--bf16 (off by default) trains in bfloat16 where the CPU has it natively, else float32."""
    summary = train(_options(dataset_root, tmp_path / "bf16", epochs=1, bf16=True))
    assert load_checkpoint(tmp_path / "bf16" / "last.pt")["options"]["bf16"] is True
    assert 0 < summary["history"][0]["train_loss"] < float("inf")


def test_float32_without_channels_last_trains_too(dataset_root, tmp_path):
    summary = train(
        _options(dataset_root, tmp_path / "fp32", epochs=1, bf16=False, channels_last=False)
    )
    assert summary["history"][0]["train_loss"] > 0


def test_cpu_autocast_only_where_the_cpu_has_native_bf16(monkeypatch):
    monkeypatch.setattr(runtime, "cpu_has_bf16_kernels", lambda: True)
    monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: True)
    assert runtime.autocast_dtype(CPU, cpu_bf16=True) is torch.bfloat16
    assert runtime.autocast_dtype(CPU, cpu_bf16=False) is None
    # oneDNN's emulated bfloat16 (AVX-512 without BF16) is slower than float32: not used.
    monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: False)
    assert runtime.autocast_dtype(CPU, cpu_bf16=True) is None
    monkeypatch.setattr(runtime, "cpu_has_bf16_kernels", lambda: False)
    assert runtime.autocast_dtype(CPU, cpu_bf16=True) is None
    monkeypatch.undo()
    cpuinfo = Path("/proc/cpuinfo")
    if platform.machine() != "x86_64" or not cpuinfo.is_file():
        return
    # The probes agree with the CPU's flags: oneDNN's bfloat16 kernels need AVX-512 BW, VL
    # and DQ; native bfloat16 is AVX-512 BF16 or AMX.
    lines = cpuinfo.read_text().splitlines()
    flags = set(next(ln for ln in lines if ln.startswith("flags")).split())
    assert runtime.cpu_has_bf16_kernels() == ({"avx512bw", "avx512vl", "avx512dq"} <= flags)
    assert runtime.cpu_has_native_bf16() == bool({"avx512_bf16", "amx_tile"} & flags)


def test_bad_runs_are_refused(dataset_root, tmp_path):
    out = tmp_path / "r"
    train(_options(dataset_root, out, epochs=1))
    with pytest.raises(FileExistsError, match="pass --resume"):
        train(_options(dataset_root, out, epochs=2))
    with pytest.raises(ValueError, match="^--frames must be at least 1"):  # before last.pt's
        train(_options(dataset_root, out, model_overrides={"num_frames": 0}))
    with pytest.raises(ValueError, match=r"lr=0.1 \(--lr\) differs"):
        train(_options(dataset_root, out, epochs=2, lr=0.1, resume=True))
    with pytest.raises(ValueError, match=r"bf16=True \(--bf16\) differs"):
        train(_options(dataset_root, out, epochs=2, bf16=True, resume=True))
    with pytest.raises(ValueError, match=r"colour_jitter=0.4 \(--colour-jitter\) differs"):
        train(_options(dataset_root, out, epochs=2, colour_jitter=0.4, resume=True))
    # A checkpoint from before an option existed resumes when the option keeps its default.
    ckpt = load_checkpoint(out / "last.pt")
    del ckpt["options"]["colour_jitter"]
    torch.save(ckpt, out / "last.pt")
    assert train(_options(dataset_root, out, epochs=2, resume=True))["epochs_done"] == 2
    # A run whose variant's defaults have changed since: the differing field is named.
    ckpt = load_checkpoint(out / "last.pt")
    other = {"dataset": "clip", "clip": "dataset"}
    ckpt["config"]["input_norm"] = other[ckpt["config"]["input_norm"]]
    torch.save(ckpt, out / "last.pt")
    with pytest.raises(ValueError, match=r"model config in input_norm=.*pass the run's --input"):
        train(_options(dataset_root, out, epochs=3, resume=True))
    with pytest.raises(ValueError, match=r"pass the run's --input-norm \w+ --keep-time-stages 0"):
        overrides = {"keep_time_stages": 1}
        train(_options(dataset_root, out, epochs=3, resume=True, model_overrides=overrides))
    # Passing the run's value resumes it, though the run itself was started without it.
    run_value = {"input_norm": ckpt["config"]["input_norm"]}
    resumed = _options(dataset_root, out, epochs=3, resume=True, model_overrides=run_value)
    assert train(resumed)["epochs_done"] == 3
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        train(_options(dataset_root, tmp_path / "new", resume=True))
    with pytest.raises(rdata.DatasetError, match="cannot hold out 2"):
        train(_options(dataset_root, tmp_path / "v", val="heldout"))  # one training condition
    with pytest.raises(ValueError, match="--cache-frames needs --workers 0"):
        train(_options(dataset_root, tmp_path / "c", cache_frames=True, workers=1))
    with pytest.raises(ValueError, match="--batch"):
        train(_options(dataset_root, tmp_path / "b", batch_size=0))


def test_a_run_begun_before_the_masking_guard_resumes_without_it(dataset_root, tmp_path, capsys):
    out = tmp_path / "old"
    train(_options(dataset_root, out, stop_after=1))
    ckpt = load_checkpoint(out / "last.pt")
    assert ckpt["config"]["mask_keep_one"] is True
    del ckpt["config"]["mask_keep_one"]  # as written before the field existed
    torch.save(ckpt, out / "last.pt")
    train(_options(dataset_root, out, resume=True, stop_after=2))
    assert "resuming with the run's mask_keep_one=False" in capsys.readouterr().err
    model, _ = model_from_checkpoint(load_checkpoint(out / "last.pt"))
    assert model.config.mask_keep_one is False and model.head.mask_keep_one is False


def test_cache_frames_that_cannot_fit_are_refused_before_decoding(
    dataset_root, tmp_path, monkeypatch, capsys
):
    free = runtime.available_memory_bytes()
    if Path("/proc/meminfo").is_file():
        assert free is not None and free > 0
    records = rdata.open_dataset(dataset_root).split("train")
    need = sum(r.frames for r in records) * 55 * 55 * 3  # 48 px crops: 55 x 55 working frames
    monkeypatch.setattr(runtime, "available_memory_bytes", lambda: need - 1)
    decoded = []
    monkeypatch.setattr(rdata.FrameCache, "frames", lambda self, r: decoded.append(r))
    with pytest.raises(ValueError, match=r"--cache-frames: .* need about .* drop --cache-frames"):
        train(_options(dataset_root, tmp_path / "r", cache_frames=True))
    assert not decoded and not (tmp_path / "r" / "last.pt").exists()
    monkeypatch.undo()
    monkeypatch.setattr(runtime, "available_memory_bytes", lambda: need)
    train(_options(dataset_root, tmp_path / "r", epochs=1, cache_frames=True))
    assert f"{len(records)} clips of {dataset_root} at 48 px" in capsys.readouterr().err


def test_a_run_starts_from_another_runs_weights_at_another_crop_size(dataset_root, tmp_path):
    first = tmp_path / "first"
    train(_options(dataset_root, first, epochs=1))  # the tiny variant's 48 px
    start = load_checkpoint(first / "last.pt")["model"]
    # At a learning rate of 1e-12 the parameters stay where --init put them (the BatchNorm
    # running statistics, buffers, follow the new inputs regardless).
    options = _options(
        dataset_root,
        tmp_path / "second",
        epochs=1,
        init=str(first / "last.pt"),
        lr=1e-12,
        model_overrides={"crop_px": 32},
    )
    train(options)
    ckpt = load_checkpoint(tmp_path / "second" / "last.pt")
    assert ckpt["config"]["crop_px"] == 32 and ckpt["options"]["init"] == str(first / "last.pt")
    classes = len(ckpt["class_names"])
    model = build_rrcommnet(config=get_config("rrcommnet-tiny", num_classes=classes))
    names = [name for name, _ in model.named_parameters()]
    assert all(torch.allclose(ckpt["model"][n], start[n], atol=1e-9) for n in names)
    # Without --init the same run starts elsewhere.
    train(
        _options(
            dataset_root, tmp_path / "fresh", epochs=1, lr=1e-12, model_overrides={"crop_px": 32}
        )
    )
    fresh = load_checkpoint(tmp_path / "fresh" / "last.pt")["model"]
    assert not all(torch.allclose(fresh[n], start[n], atol=1e-3) for n in names)
    # Another network is refused, naming the field; so is a checkpoint of other classes.
    other = _options(
        dataset_root,
        tmp_path / "x",
        init=str(first / "last.pt"),
        model_overrides={"num_frames": 16},
    )
    with pytest.raises(ValueError, match=r"--init .*num_frames=16 \(checkpoint: 8\)"):
        train(other)
    renamed = load_checkpoint(first / "last.pt")
    renamed["class_names"] = list(reversed(renamed["class_names"]))
    torch.save(renamed, tmp_path / "renamed.pt")
    with pytest.raises(rdata.DatasetError, match="differ from those the checkpoint"):
        train(_options(dataset_root, tmp_path / "w", init=str(tmp_path / "renamed.pt")))
    with pytest.raises(ValueError, match="--pretrained and --init exclude each other"):
        train(_options(dataset_root, tmp_path / "y", init="a.pt", pretrained="k.pth"))
    with pytest.raises(FileNotFoundError, match="checkpoint not found: nowhere.pt"):
        train(_options(dataset_root, tmp_path / "z", init="nowhere.pt"))


def test_a_diverging_run_stops_and_saves_no_broken_epoch(dataset_root, tmp_path, capsys):
    """A learning rate far too high blows the weights up: the run stops with an error naming
    the epoch and batch, and whatever checkpoint it left holds finite weights only; a
    checkpoint with NaN weights is refused by name instead of scoring NaN."""
    from aqua_sim.cli import main

    out = tmp_path / "r"
    code = main(
        ["train", "--data", str(dataset_root), "--out", str(out), "--model", "rrcommnet-tiny",
         "--epochs", "6", "--batch", "3", "--val", "none", "--workers", "0", "--fp32",
         "--lr", "1e30", "--no-progress"]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "error: training diverged" in err and "lower --lr" in err
    if (out / "last.pt").exists():
        ckpt = load_checkpoint(out / "last.pt")
        assert not rtrain.non_finite_tensors(ckpt["model"])
        assert ckpt["epoch"] < 6
    ckpt = load_checkpoint(_trained_once(dataset_root, tmp_path / "ok"))
    ckpt["model"]["head.classifier.bias"] = torch.full_like(
        ckpt["model"]["head.classifier.bias"], float("nan")
    )
    with pytest.raises(ValueError, match=r"bad\.pt: 1 weight tensors hold NaN"):
        model_from_checkpoint(ckpt, "bad.pt")


def _trained_once(dataset_root, out) -> Path:
    train(_options(dataset_root, out, epochs=1, bf16=False))
    return out / "last.pt"


def test_a_file_that_is_not_a_checkpoint_is_named(tmp_path):
    junk = tmp_path / "dataset.json"
    junk.write_text('{"not": "a checkpoint"}\n')
    with pytest.raises(ValueError, match=r"dataset\.json: not a PyTorch checkpoint"):
        load_checkpoint(junk)


def test_cli_train_names_a_missing_dataset(tmp_path, capsys):
    from aqua_sim.cli import main

    code = main(["train", "--data", str(tmp_path / "nothing"), "--out", str(tmp_path / "r")])
    assert code == 2
    assert f"dataset folder not found: {tmp_path / 'nothing'}" in capsys.readouterr().err


def test_interrupted_checkpoint_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "last.pt"
    rtrain.atomic_torch_save({"epoch": 1}, path)
    before = path.read_bytes()

    def torn_save(obj, f):
        f.write(b"half a checkpoint")
        raise KeyboardInterrupt

    monkeypatch.setattr(rtrain.torch, "save", torn_save)
    with pytest.raises(KeyboardInterrupt):
        rtrain.atomic_torch_save({"epoch": 2}, path)
    assert path.read_bytes() == before
    assert not list(tmp_path.glob(".*.tmp"))


def test_heldout_validation_takes_whole_conditions():
    records = [
        rdata.ClipRecord(Path(f"/x/{c}_{i}.mp4"), f"train/{c}_{i}.mp4", i % 3, "A", c, 30)
        for c in ("pool", "lake", "ocean", "reef")
        for i in range(3)
    ]

    class FakeDataset:
        root = Path("/x")

        def split(self, name):
            return records

    options = TrainOptions(data="/x", out="/y", val="heldout", val_conditions=2, seed=5)
    train_part, val_part = run_data.split_train_val(FakeDataset(), options)
    held = {r.condition for r in val_part}
    assert len(held) == 2 and not held & {r.condition for r in train_part}
    assert len(train_part) + len(val_part) == len(records)
    again = run_data.split_train_val(FakeDataset(), options)[1]
    assert [r.rel_path for r in again] == [r.rel_path for r in val_part]  # seeded


def test_warmup_then_cosine_schedule():
    factor = repoch.warmup_cosine(100, 0.05)
    assert factor(0) == pytest.approx(0.2) and factor(4) == pytest.approx(1.0)
    values = [factor(s) for s in range(5, 100)]
    assert all(a >= b for a, b in zip(values, values[1:], strict=False))
    assert values[-1] < 0.01


def test_default_learning_rate_depends_on_the_starting_weights():
    assert TrainOptions(data="d", out="o").lr == rtrain.SCRATCH_LR == 1e-3
    assert TrainOptions(data="d", out="o", pretrained="k.pth").lr == rtrain.FINETUNE_LR == 1e-4
    assert TrainOptions(data="d", out="o", pretrained="k.pth", lr=5e-4).lr == 5e-4
    assert TrainOptions(data="d", out="o", init="runs/a/last.pt").lr == rtrain.FINETUNE_LR


def test_cli_defaults_are_the_trainers():
    from aqua_sim.cli import build_parser

    args = build_parser().parse_args(["train", "--data", "d", "--out", "o"])
    defaults = TrainOptions(data="d", out="o")
    assert args.epochs is None and defaults.epochs is None  # 30, or a resumed run's own
    assert (args.bf16, defaults.bf16) == (False, False)  # float32 on a CPU unless --bf16
    assert (args.model, args.batch, args.accum) == (
        defaults.model,
        defaults.batch_size,
        defaults.accum_steps,
    )
    assert TrainOptions(data="d", out="o", lr=args.lr).lr == defaults.lr
    assert args.crop_scales == defaults.crop_scales == rdata.CROP_SCALES
    assert args.colour_jitter == defaults.colour_jitter == 0.0
    assert (args.val, args.val_conditions, args.workers) == (
        defaults.val,
        defaults.val_conditions,
        defaults.workers,
    )
    with pytest.raises(SystemExit):
        build_parser().parse_args(["train", "--data", "d", "--out", "o", "--crop-scales", "a,b"])
    with pytest.raises(ValueError, match="--crop-scales"):
        TrainOptions(data="d", out="o", crop_scales=(1.0, 0.1)).validate()
    with pytest.raises(ValueError, match="--colour-jitter"):
        TrainOptions(data="d", out="o", colour_jitter=1.5).validate()


def test_colour_jitter_has_one_spelling_and_older_commands_and_runs_still_work(
    dataset_root, tmp_path, capsys
):
    from aqua_sim.cli import build_parser, main

    parse = build_parser().parse_args
    assert (
        parse(["train", "--data", "d", "--out", "o", "--color-jitter", "0.3"]).colour_jitter == 0.3
    )
    assert (
        parse(["train", "--data", "d", "--out", "o", "--colour-jitter", "0.2"]).colour_jitter == 0.2
    )
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    shown = capsys.readouterr().out
    assert "--colour-jitter" in shown and "--color-jitter" not in shown
    # A run saved before the rename (its options say color_jitter) resumes under the new name,
    # and a changed tint is still refused.
    out = tmp_path / "old"
    train(_options(dataset_root, out, epochs=2, stop_after=1, colour_jitter=0.4))
    ckpt = torch.load(out / "last.pt", weights_only=True)
    ckpt["options"]["color_jitter"] = ckpt["options"].pop("colour_jitter")
    torch.save(ckpt, out / "last.pt")
    assert load_checkpoint(out / "last.pt")["options"]["colour_jitter"] == 0.4
    with pytest.raises(ValueError, match=r"colour_jitter=0.0 \(--colour-jitter\) differs .* 0.4"):
        train(_options(dataset_root, out, resume=True, epochs=None))
    resumed = train(_options(dataset_root, out, resume=True, epochs=None, colour_jitter=0.4))
    assert resumed["epochs_done"] == 2
