"""Train RRCommNet on a generated dataset: seeded, checkpointed every epoch, resumable.

A run lives in one folder: ``last.pt`` (model, optimizer, scheduler, epoch, config, class
names, metrics history), ``best.pt`` (weights of the epoch with the best validation accuracy),
``metrics.jsonl`` (one line per epoch) and ``options.json``. Every file is written under a
temporary name and renamed, so a run killed at any moment leaves the last complete epoch, and
``resume=True`` continues from it. All randomness of an epoch (order, windows, crops, flips,
dropout, BERT masks) is drawn from ``(seed, epoch)``, so a resumed run equals an uninterrupted
one.

Validation picks the best checkpoint. By default it holds out ``val_conditions`` whole water
conditions of the training split (the test split stays unseen, as in the paper's protocol);
``val="test"`` validates on the test split instead, which makes the test figures optimistic.
It scores the centre crop of every test input of a clip (``data.test_chunks``: consecutive
windows, or one input over the whole clip), cheaper than the 10 crops of ``evaluate``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader
from tqdm import tqdm

from aqua_sim.io import atomic_open, write_text
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import runtime
from aqua_sim.rrcommnet.model import (
    DEFAULT_CPU_VARIANT,
    RRCommNet,
    RRCommNetConfig,
    build_rrcommnet,
    get_config,
    load_pretrained_backbone,
    torch_load_problem,
)

CHECKPOINT_FORMAT = "aqua-sim-rrcommnet/1"
# AdamW peak learning rates. The paper's 1e-4 fine-tunes Kinetics weights; from random weights
# the CPU variant learns several times faster at 1e-3.
FINETUNE_LR = 1e-4
SCRATCH_LR = 1e-3
DEFAULT_EPOCHS = 30
# Options that define the run: a resume must not change them (it would not continue the run).
_RUN_DEFINING = (
    "model",
    "batch_size",
    "accum_steps",
    "lr",
    "weight_decay",
    "warmup_frac",
    "seed",
    "val",
    "val_conditions",
    "flip",
    "crop_scales",
    "color_jitter",
    "bf16",
    "init",
)  # model_overrides are checked through the model config they resolve to (``train``)


@dataclasses.dataclass
class TrainOptions:
    """What ``aqua-sim train`` takes; stored in every checkpoint."""

    data: str
    out: str
    model: str = DEFAULT_CPU_VARIANT
    epochs: int | None = None  # None: DEFAULT_EPOCHS, or with resume the run's own
    batch_size: int = 8
    accum_steps: int = 1  # optimizer step every accum_steps batches (effective batch grows)
    lr: float | None = None  # AdamW peak; None: FINETUNE_LR with --pretrained, else SCRATCH_LR
    weight_decay: float = 0.01
    warmup_frac: float = 0.05  # linear warm-up over this fraction of all steps, then cosine
    seed: int = 0
    val: str = "heldout"  # "heldout" (val_conditions training conditions), "test" or "none"
    val_conditions: int = 2
    flip: bool = True
    crop_scales: tuple[float, ...] = rdata.CROP_SCALES  # of the short side, drawn per clip
    color_jitter: float = 0.0  # per-clip tint strength (rdata.color_jitter); 0: the paper's recipe
    # CPU: bfloat16 autocast where the CPU has it natively (CUDA: always AMP). Off by default:
    # with torch 2.13's oneDNN it diverged or crashed on an AVX-512 BF16 AMD EPYC (Zen 4).
    bf16: bool = False
    channels_last: bool = True
    device: str = "auto"
    workers: int = 1
    cache_frames: bool = False  # keep decoded clips in memory (needs workers=0)
    threads: int = 0  # torch CPU threads; 0: torch's default (one per core)
    pretrained: str | None = None
    init: str | None = None  # an aqua-sim checkpoint whose weights the run starts from
    resume: bool = False
    stop_after: int | None = None  # end this invocation after that epoch (resume later)
    progress: bool = True
    model_overrides: dict = dataclasses.field(default_factory=dict)  # RRCommNetConfig fields

    def __post_init__(self) -> None:
        if self.lr is None:
            self.lr = FINETUNE_LR if self.pretrained or self.init else SCRATCH_LR

    def validate(self) -> None:
        checks = [
            (
                self.epochs is None or self.epochs >= 1,
                f"--epochs must be at least 1, got {self.epochs}",
            ),
            (self.batch_size >= 1, f"--batch must be at least 1, got {self.batch_size}"),
            (self.accum_steps >= 1, f"--accum must be at least 1, got {self.accum_steps}"),
            (self.lr > 0, f"--lr must be positive, got {self.lr}"),
            (self.workers >= 0, f"--workers must be non-negative, got {self.workers}"),
            (not (self.cache_frames and self.workers), "--cache-frames needs --workers 0"),
            (not (self.pretrained and self.init), "--pretrained and --init exclude each other"),
            (
                self.val in ("heldout", "test", "none"),
                f"--val must be heldout, test or none, got {self.val!r}",
            ),
            (
                len(self.crop_scales) > 0 and all(0.3 <= c <= 1.0 for c in self.crop_scales),
                f"--crop-scales must lie in [0.3, 1], got {self.crop_scales}",
            ),
            (
                0.0 <= self.color_jitter < 1.0,
                f"--color-jitter must lie in [0, 1), got {self.color_jitter}",
            ),
            (
                0.0 <= self.warmup_frac < 1.0,
                f"warmup_frac must lie in [0, 1), got {self.warmup_frac}",
            ),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)


# ---------------------------------------------------------------------------------------------
# Checkpoints.


class TrainingDiverged(ValueError):
    """The training loss became NaN or infinite; the epoch in progress is not saved."""


def _restart_advice(amp_dtype) -> str:
    return "Start again with a lower --lr" + (" or without --bf16" if amp_dtype else "")


def atomic_torch_save(obj, path: Path) -> None:
    """``torch.save`` through the dataset writer's atomic open: a torn write keeps the old file."""
    with atomic_open(path, "wb") as f:
        torch.save(obj, f)


def load_checkpoint(path: str | Path) -> dict:
    """A checkpoint of this trainer (``last.pt`` or ``best.pt``), loaded with weights_only."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ValueError(f"cannot read checkpoint {path}: {torch_load_problem(exc)}") from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path} is not an aqua-sim RRCommNet checkpoint")
    return ckpt


def non_finite_tensors(state: dict) -> list[str]:
    """Names of the floating-point tensors of a state dict that hold NaN or infinite values."""
    return [
        name
        for name, value in state.items()
        if torch.is_tensor(value) and value.is_floating_point() and not value.isfinite().all()
    ]


def model_from_checkpoint(
    ckpt: dict, path: str | Path = "checkpoint"
) -> tuple[RRCommNet, list[str]]:
    """The trained network (eval mode, CPU) and its class names; refuses NaN weights."""
    broken = non_finite_tensors(ckpt["model"])
    if broken:
        raise ValueError(
            f"{path}: {len(broken)} weight tensors hold NaN or infinite values (first "
            f"{broken[0]}): the run that wrote it diverged"
        )
    config = RRCommNetConfig.from_dict(ckpt["config"])
    model = build_rrcommnet(config=config)
    model.load_state_dict(ckpt["model"])
    return model.eval(), list(ckpt["class_names"])


def check_classes(ckpt_classes, dataset: rdata.GestureDataset, ckpt_path) -> None:
    """Refuse a dataset whose classes (names or order) differ from the checkpoint's."""
    if list(ckpt_classes) != list(dataset.classes):
        raise rdata.DatasetError(
            f"classes of {dataset.root / 'classInd.txt'} {list(dataset.classes)} differ from those "
            f"the checkpoint {ckpt_path} was trained on {list(ckpt_classes)}"
        )


# Config fields that shape no tensor of the network: a run may start from a checkpoint's weights
# with other values of these (e.g. trained at 64 px, continued at 112 px).
INPUT_ONLY_FIELDS = (
    "crop_px",
    "input_norm",
    "temporal_sampling",
    "frame_step",
    "dropout",
    "mask_prob",
    "mask_keep_one",
)


def config_differences(
    ours: RRCommNetConfig, theirs: RRCommNetConfig, *, label: str, ignore=()
) -> list[str]:
    """The fields where two model configs differ, as ``name=ours (label: theirs)``."""
    return [
        f"{f.name}={getattr(ours, f.name)!r} ({label}: {getattr(theirs, f.name)!r})"
        for f in dataclasses.fields(RRCommNetConfig)
        if f.name not in ignore and getattr(ours, f.name) != getattr(theirs, f.name)
    ]


def init_from_checkpoint(model: RRCommNet, path: str | Path, dataset: rdata.GestureDataset) -> dict:
    """Load an earlier run's weights into ``model``, which must be the same network (its
    input may differ, ``INPUT_ONLY_FIELDS``); returns the checkpoint."""
    ckpt = load_checkpoint(path)
    check_classes(ckpt["class_names"], dataset, path)
    then = RRCommNetConfig.from_dict(ckpt["config"])
    differ = config_differences(model.config, then, label="checkpoint", ignore=INPUT_ONLY_FIELDS)
    if differ:
        raise ValueError(
            f"--init {path}: its network differs from this run's in {', '.join(differ)}; only "
            f"{', '.join(INPUT_ONLY_FIELDS)} may change (pass the checkpoint's --model, --frames)"
        )
    model.load_state_dict(ckpt["model"])
    return ckpt


# ---------------------------------------------------------------------------------------------
# Data split and schedule.


def split_train_val(dataset: rdata.GestureDataset, options: TrainOptions):
    """Training records and validation records (maybe empty) as the options ask."""
    train = dataset.split("train")
    if options.val == "test":
        return train, dataset.split("test")
    if options.val == "none" or options.val_conditions == 0:
        return train, []
    conditions = sorted({r.condition for r in train})
    if len(conditions) <= options.val_conditions:
        raise rdata.DatasetError(
            f"{dataset.root / 'train' / 'metadata.jsonl'} has {len(conditions)} training "
            f"conditions; cannot hold out {options.val_conditions} for validation "
            "(use --val test or --val none)"
        )
    rng = np.random.default_rng([options.seed, 7])
    held = set(rng.choice(conditions, size=options.val_conditions, replace=False).tolist())
    return [r for r in train if r.condition not in held], [r for r in train if r.condition in held]


def warmup_cosine(total_steps: int, warmup_frac: float):
    """LR multiplier per optimizer step: linear warm-up, then cosine decay to zero."""
    warmup = max(1, int(round(total_steps * warmup_frac)))

    def factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress = min(1.0, (step - warmup) / max(1, total_steps - warmup))
        return 0.5 * (1.0 + math.cos(math.pi * progress))

    return factor


def epoch_generator_seed(seed: int, epoch: int) -> int:
    """Torch seed of one epoch (dropout, BERT masks), a pure function of the run seed."""
    return int(np.random.SeedSequence([seed, epoch, 3]).generate_state(1)[0])


# ---------------------------------------------------------------------------------------------
# One epoch, validation.


def train_one_epoch(
    model,
    loader,
    optimizer,
    scheduler,
    *,
    device,
    amp_dtype,
    scaler,
    accum_steps: int,
    progress: bool,
    epoch: int,
) -> dict:
    """One pass over the loader; returns loss, accuracy and timing."""
    model.train()
    total_loss, correct, seen, steps, step_time_s = 0.0, 0, 0, 0, 0.0
    num_batches = len(loader)
    bar = tqdm(loader, desc=f"epoch {epoch}", unit="batch", disable=not progress, leave=False)
    optimizer.zero_grad(set_to_none=True)
    for i, (clips, labels) in enumerate(bar):
        t0 = time.perf_counter()
        clips, labels = clips.to(device, non_blocking=True), labels.to(device)
        # Batches of a group count equally; the last group of an epoch may be short.
        group = min(accum_steps, num_batches - (i // accum_steps) * accum_steps)
        with runtime.autocast(device, amp_dtype):
            logits = model(clips)
            loss = F.cross_entropy(logits.float(), labels)
        loss_value = float(loss.detach())  # the one host sync of the step
        if not math.isfinite(loss_value):
            raise TrainingDiverged(
                f"training diverged: the loss became {loss_value:g} at epoch {epoch}, batch "
                f"{i + 1} of {num_batches} ({amp_dtype or torch.float32}); nothing of this epoch "
                f"was saved, so last.pt and best.pt hold earlier epochs only. "
                f"{_restart_advice(amp_dtype)}"
            )
        scaler.scale(loss / group).backward()
        if (i + 1) % accum_steps == 0 or i + 1 == num_batches:
            scaler.step(optimizer)
            scaler.update()
            optimizer.zero_grad(set_to_none=True)
            scheduler.step()
            steps += 1
        step_time_s += time.perf_counter() - t0
        total_loss += loss_value * len(labels)
        correct += int((logits.argmax(1) == labels).sum())
        seen += len(labels)
        bar.set_postfix(loss=f"{total_loss / seen:.3f}", acc=f"{correct / seen:.2f}")
    bar.close()
    return {
        "train_loss": total_loss / seen,
        "train_accuracy": correct / seen,
        "optimizer_steps": steps,
        "compute_time_s": step_time_s,
    }


@torch.no_grad()
def validate(
    model, records, *, config: RRCommNetConfig, device, amp_dtype, workers: int, cache=None
) -> float:
    """Accuracy over ``records``: centre crop of every test input of a clip, scores averaged."""
    if not records:
        return float("nan")
    model.eval()
    loader = DataLoader(
        rdata.WholeClips(records, crop_px=config.crop_px, cache=cache),
        batch_size=None,
        num_workers=0 if cache is not None else workers,
        worker_init_fn=rdata.worker_init,
        generator=rdata.loader_generator(),
    )
    transform = rdata.CenterCropTransform(crop_px=config.crop_px, input_norm=config.input_norm)
    correct = 0
    for frames, label, _ in loader:
        chunks = rdata.model_test_chunks(len(frames), config)
        batch = torch.stack([transform(frames[idx]) for idx in chunks]).to(device)
        with runtime.autocast(device, amp_dtype):
            scores = model(batch).float().mean(0)
        correct += int(scores.argmax()) == int(label)
    return correct / len(records)


# ---------------------------------------------------------------------------------------------
# The run.


# Command-line flags of the run-defining options whose flag is not --<name with dashes>.
_FLAGS = {
    "batch_size": "--batch",
    "accum_steps": "--accum",
    "flip": "--no-flip",
    "bf16": "--bf16",
    "warmup_frac": "no flag: TrainOptions.warmup_frac",
}


def _flag(name: str) -> str:
    return _FLAGS.get(name, "--" + name.replace("_", "-"))


def _check_resume(options: TrainOptions, ckpt: dict, path: Path) -> None:
    stored = ckpt["options"]
    defaults = {f.name: f.default for f in dataclasses.fields(TrainOptions)}
    for name in _RUN_DEFINING:  # an option newer than the checkpoint had its default then
        then = stored.get(name, defaults[name])
        if then != getattr(options, name):
            raise ValueError(
                f"cannot resume {path}: {name}={getattr(options, name)!r} ({_flag(name)}) "
                f"differs from the run's {then!r}; resume with the run's options or start a new "
                f"--out"
            )
    if options.epochs < ckpt["epoch"]:
        raise ValueError(
            f"cannot resume {path}: it has {ckpt['epoch']} epochs, --epochs is {options.epochs}"
        )


def check_cache_fits(dataset, records, *, crop_px: int) -> None:
    """Before any clip is decoded: say what ``--cache-frames`` will hold, and refuse it when
    that alone exceeds the memory available now (an out-of-memory kill would come only after
    the first epoch's decoding, many minutes in)."""
    width, height = dataset.info.get("width"), dataset.info.get("height")
    if not (isinstance(width, int) and isinstance(height, int)):
        return  # not written by generate.py: the frame size is not known before decoding
    need = rdata.FrameCache.expected_nbytes(records, width=width, height=height, crop_px=crop_px)
    free = runtime.available_memory_bytes()
    where = f"{len(records)} clips of {dataset.root} at {crop_px} px"
    if free is not None and need > free:
        raise ValueError(
            f"--cache-frames: the decoded frames of {where} need about {_size(need)}, but "
            f"{_size(free)} is available; drop --cache-frames (and decode every epoch "
            "with --workers 1) or use a smaller --crop-px"
        )
    free_text = f", {_size(free)} available" if free is not None else ""
    print(f"--cache-frames: {where} take about {_size(need)}{free_text}", file=sys.stderr)


def _size(nbytes: int) -> str:
    return f"{nbytes / 1e9:.1f} GB" if nbytes >= 1e8 else f"{nbytes / 1e6:.1f} MB"


# Model config fields that `aqua-sim train` options set, and those options (cli.py reads them
# into model_overrides; a refused resume names them).
CONFIG_FLAGS = {
    "num_frames": "--frames",
    "crop_px": "--crop-px",
    "input_norm": "--input-norm",
    "temporal_sampling": "--temporal-sampling",
    "keep_time_stages": "--keep-time-stages",
}


def _check_model_flags(options: TrainOptions) -> None:
    """Refuse bad --frames / --crop-px / ... before anything is read, naming the flag."""
    try:
        get_config(options.model, num_classes=2, **options.model_overrides)
    except ValueError as exc:
        message = str(exc)
        for name, flag in CONFIG_FLAGS.items():
            if message.startswith(name):
                message = flag + message[len(name) :]
        raise ValueError(message) from None


# Config fields a resumed run keeps from its checkpoint whatever the variant now says: they
# shape no tensor and no option sets them, so a run begun before they existed goes on as it began.
KEPT_ON_RESUME = ("mask_keep_one",)


def _resumed_config(
    config: RRCommNetConfig, ckpt: dict, path: Path, *, model_name: str
) -> RRCommNetConfig:
    """``config`` with the run's ``KEPT_ON_RESUME`` values; refused if anything else differs."""
    stored = RRCommNetConfig.from_dict(ckpt["config"])
    kept = {name: getattr(stored, name) for name in KEPT_ON_RESUME}
    for name, value in kept.items():
        if value != getattr(config, name):
            print(f"resuming with the run's {name}={value!r}", file=sys.stderr)
    config = dataclasses.replace(config, **kept)
    if stored != config:
        fields = config_differences(config, stored, label="run")
        flags = [
            f"{flag} {getattr(stored, name)}"
            for name, flag in CONFIG_FLAGS.items()
            if getattr(stored, name) != getattr(config, name)
        ]
        fix = f"pass the run's {' '.join(flags)}" if flags else "resume with the run's --model"
        raise ValueError(
            f"cannot resume {path}: --model {model_name} differs from the run's "
            f"model config in {', '.join(fields)} (the options differ, or a variant's default "
            f"has changed since the run began): {fix}"
        )
    return config


def train(options: TrainOptions) -> dict:
    """Run (or resume) training as ``options`` say; returns a summary of the run."""
    options.validate()
    _check_model_flags(options)
    out = Path(options.out)
    last_path, best_path = out / "last.pt", out / "best.pt"
    metrics_path = out / "metrics.jsonl"
    if last_path.exists() and not options.resume:
        raise FileExistsError(
            f"{last_path} exists: pass --resume to continue it, or choose a new --out"
        )
    if options.resume and not last_path.exists():
        raise FileNotFoundError(f"--resume: no checkpoint {last_path} to resume from")

    runtime.tune_glibc_malloc()
    runtime.set_threads(options.threads)
    torch.manual_seed(options.seed)
    dataset = rdata.open_dataset(options.data)
    train_records, val_records = split_train_val(dataset, options)
    config = get_config(options.model, num_classes=len(dataset.classes), **options.model_overrides)
    device = runtime.pick_device(options.device)
    amp_dtype = runtime.autocast_dtype(device, cpu_bf16=options.bf16)
    if device.type == "cpu" and options.bf16 and amp_dtype is None:
        print(
            "this CPU has no native bfloat16 (AVX-512 BF16 or AMX), where float32 is faster: "
            "training in float32",
            file=sys.stderr,
        )
    ckpt = None
    if options.epochs is None and not options.resume:
        options.epochs = DEFAULT_EPOCHS
    if options.resume:
        ckpt = load_checkpoint(last_path)
        if options.epochs is None:  # a bare --resume continues the run's own schedule
            options.epochs = ckpt["options"].get("epochs", DEFAULT_EPOCHS)
        _check_resume(options, ckpt, last_path)
        check_classes(ckpt["class_names"], dataset, last_path)
        config = _resumed_config(config, ckpt, last_path, model_name=options.model)

    model = build_rrcommnet(config=config)
    if options.pretrained and not options.resume:
        report = load_pretrained_backbone(model, options.pretrained)
        print(
            f"pretrained backbone: {len(report['loaded'])} tensors loaded, "
            f"{len(report['skipped'])} skipped (classifier, replaced last block)",
            file=sys.stderr,
        )
    if options.init and not options.resume:
        then = init_from_checkpoint(model, options.init, dataset)
        print(
            f"initial weights from {options.init} (epoch {then['epoch']}, "
            f"{then['config']['crop_px']} px; this run {config.crop_px} px)",
            file=sys.stderr,
        )
    model = runtime.prepare_model(model, device, channels_last=options.channels_last)
    optimizer = torch.optim.AdamW(
        model.parameters(), lr=options.lr, weight_decay=options.weight_decay
    )

    sampler = rdata.EpochSampler(len(train_records), seed=options.seed)
    cache = None
    if options.cache_frames:
        check_cache_fits(dataset, train_records + val_records, crop_px=config.crop_px)
        cache = rdata.FrameCache(crop_px=config.crop_px)
    train_set = rdata.TrainClips.for_model(
        train_records,
        dataset.classes,
        config,
        seed=options.seed,
        flip=options.flip,
        cache=cache,
        crop_scales=options.crop_scales,
        color_jitter=options.color_jitter,
    )
    loader = DataLoader(
        train_set,
        batch_size=options.batch_size,
        sampler=sampler,
        num_workers=options.workers,
        worker_init_fn=rdata.worker_init,
        generator=rdata.loader_generator(),
        persistent_workers=options.workers > 0,
        pin_memory=device.type == "cuda",
    )
    steps_per_epoch = math.ceil(len(loader) / options.accum_steps)
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer, warmup_cosine(steps_per_epoch * options.epochs, options.warmup_frac)
    )
    scaler = torch.amp.GradScaler(device.type, enabled=amp_dtype == torch.float16)

    start_epoch, best_val, history = 0, -1.0, []
    if ckpt is not None:
        model.load_state_dict(ckpt["model"])
        optimizer.load_state_dict(ckpt["optimizer"])
        scheduler.load_state_dict(ckpt["scheduler"])
        if ckpt.get("scaler"):
            scaler.load_state_dict(ckpt["scaler"])
        start_epoch, best_val, history = (
            ckpt["epoch"],
            ckpt["best_val_accuracy"],
            list(ckpt["history"]),
        )
    options_dict = dataclasses.asdict(options)
    write_text(out / "options.json", json.dumps(options_dict, indent=2) + "\n")
    # The metrics file is rewritten from the checkpoint's history: no duplicate or lost lines.
    write_text(metrics_path, "".join(json.dumps(h) + "\n" for h in history))

    val_waters = sorted({r.condition for r in val_records})
    validating = (
        f"validating on {len(val_records)} clips of {', '.join(val_waters)}"
        if val_records
        else "no validation"
    )
    epochs = (
        f"epochs {start_epoch + 1}-{options.epochs}"
        if start_epoch < options.epochs
        else f"all {options.epochs} epochs already done (a larger --epochs continues it)"
    )
    print(
        f"training {options.model} ({sum(p.numel() for p in model.parameters()):,} parameters) on "
        f"{len(train_records)} clips, {validating}; device {device}, "
        f"precision {amp_dtype or torch.float32}; {epochs}",
        file=sys.stderr,
    )
    last_epoch = (
        options.epochs if options.stop_after is None else min(options.epochs, options.stop_after)
    )
    for epoch in range(start_epoch + 1, last_epoch + 1):
        t0 = time.perf_counter()
        sampler.set_epoch(epoch)
        torch.manual_seed(epoch_generator_seed(options.seed, epoch))
        stats = train_one_epoch(
            model,
            loader,
            optimizer,
            scheduler,
            device=device,
            amp_dtype=amp_dtype,
            scaler=scaler,
            accum_steps=options.accum_steps,
            progress=options.progress,
            epoch=epoch,
        )
        val_acc = validate(
            model,
            val_records,
            config=config,
            device=device,
            amp_dtype=amp_dtype,
            workers=options.workers,
            cache=cache,
        )
        improved = bool(val_records) and val_acc > best_val
        if not val_records:  # nothing to select on: the latest epoch is the best
            improved = True
        best_val = val_acc if improved and val_records else best_val
        line = {
            "epoch": epoch,
            **stats,
            "val_accuracy": val_acc if val_records else None,
            "lr": scheduler.get_last_lr()[0],
            "epoch_time_s": time.perf_counter() - t0,
            "clips_per_s": len(train_records) / max(stats["compute_time_s"], 1e-9),
            "best": improved,
        }
        history.append(line)
        state = {
            "format": CHECKPOINT_FORMAT,
            "config": config.to_dict(),
            "class_names": list(dataset.classes),
            "options": options_dict,
            "epoch": epoch,
            "best_val_accuracy": best_val,
        }
        model_state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
        broken = non_finite_tensors(model_state)
        if broken:
            raise TrainingDiverged(
                f"training diverged: after epoch {epoch} {len(broken)} weight tensors hold NaN or "
                f"infinite values (first {broken[0]}); this epoch was not saved. "
                f"{_restart_advice(amp_dtype)}"
            )
        if improved:  # best first: a kill between the two writes only repeats this epoch
            atomic_torch_save(
                {**state, "model": model_state, "val_accuracy": line["val_accuracy"]}, best_path
            )
        atomic_torch_save(
            {
                **state,
                "model": model_state,
                "optimizer": optimizer.state_dict(),
                "scheduler": scheduler.state_dict(),
                "scaler": scaler.state_dict() if scaler.is_enabled() else None,
                "history": history,
            },
            last_path,
        )
        with open(metrics_path, "a") as f:
            f.write(json.dumps(line) + "\n")
        val_text = f"{val_acc:.3f}" if val_records else "-"
        print(
            f"epoch {epoch}/{options.epochs}: loss {stats['train_loss']:.4f} train acc "
            f"{stats['train_accuracy']:.3f} val acc {val_text} ({line['epoch_time_s']:.1f} s)"
            f"{' *' if improved else ''}",
            file=sys.stderr,
        )
    return {
        "out": str(out),
        "epochs_done": history[-1]["epoch"] if history else start_epoch,
        "best_val_accuracy": best_val,
        "history": history,
    }
