"""Train RRCommNet on a generated dataset: seeded, checkpointed every epoch, resumable, on one
process or several (``torchrun``, :mod:`aqua_sim.rrcommnet.distributed`).

A run lives in one folder: ``last.pt`` (model, optimizer, scheduler, epoch, config, class
names, metrics history), ``best.pt`` (weights of the epoch with the best validation accuracy),
``metrics.jsonl`` (one line per epoch) and ``options.json``. Every file is written under a
temporary name and renamed, so a run killed at any moment leaves the last complete epoch, and
``resume=True`` continues from it. All randomness of an epoch (order, windows, crops, flips,
dropout, BERT masks) is drawn from ``(seed, epoch)``, so a resumed run equals an uninterrupted
one. With several processes, rank 0 alone writes the folder and prints; each rank trains on its
share of the epoch's order, and ``batch_size`` is the batch of all of them together.

Validation picks the best checkpoint. By default it holds out ``val_conditions`` whole water
conditions of the training split (the test split stays unseen, as in the paper's protocol);
``val="test"`` validates on the test split instead, which makes the test figures optimistic.
It scores the centre crop of every test input of a clip (``data.test_chunks``: consecutive
windows, or one input over the whole clip), cheaper than the 10 crops of ``evaluate``.

Below, a run's steps in the order it takes them, and :func:`train`, which calls them: set-up
(its data from :mod:`~aqua_sim.rrcommnet.run_data`), resume, then per epoch the passes of
:mod:`~aqua_sim.rrcommnet.epoch` and the checkpoints.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from aqua_sim.io import write_text
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import distributed, run_data, runtime
from aqua_sim.rrcommnet.checkpoint import (  # noqa: F401 - imported from here by callers
    CHECKPOINT_FORMAT,
    INPUT_ONLY_FIELDS,
    KEPT_ON_RESUME,
    atomic_torch_save,
    check_classes,
    config_differences,
    init_from_checkpoint,
    load_checkpoint,
    model_from_checkpoint,
    non_finite_tensors,
    resumed_config,
)
from aqua_sim.rrcommnet.distributed import Processes
from aqua_sim.rrcommnet.epoch import (
    TrainingDiverged,
    epoch_generator_seed,
    restart_advice,
    train_one_epoch,
    validate,
    warmup_cosine,
)
from aqua_sim.rrcommnet.model import (
    RRCommNet,
    RRCommNetConfig,
    build_rrcommnet,
    get_config,
    load_pretrained_backbone,
)
from aqua_sim.rrcommnet.options import (  # noqa: F401 - imported from here by callers
    CONFIG_FLAGS,
    DEFAULT_EPOCHS,
    FINETUNE_LR,
    SCRATCH_LR,
    TrainOptions,
    check_model_flags,
    check_resume,
    check_run_folder,
)


@dataclasses.dataclass
class TrainingRun:
    """A run as ``_set_up`` made it: what the loop reads, and the state it carries on."""

    options: TrainOptions
    processes: Processes
    dataset: rdata.GestureDataset
    train_records: list
    val_records: list
    config: RRCommNetConfig
    device: torch.device
    amp_dtype: torch.dtype | None
    net: RRCommNet  # the bare network: what is saved
    model: torch.nn.Module  # what the loop calls: ``net``, or its DDP wrapper
    optimizer: torch.optim.Optimizer
    scheduler: torch.optim.lr_scheduler.LRScheduler
    scaler: torch.amp.GradScaler
    sampler: rdata.EpochSampler
    loader: DataLoader
    cache: rdata.FrameCache | None
    checkpoint: dict | None  # last.pt of the run resumed, else None
    start_epoch: int = 0
    best_val: float = -1.0
    history: list = dataclasses.field(default_factory=list)

    @property
    def out(self) -> Path:
        return Path(self.options.out)

    def say(self, text: str) -> None:
        """A line on stderr, from rank 0 only."""
        if self.processes.is_main:
            print(text, file=sys.stderr)


def _initial_network(options, config, dataset, say) -> RRCommNet:
    """Fresh weights (seeded), Kinetics weights (``--pretrained``) or a run's (``--init``)."""
    model = build_rrcommnet(config=config)
    if options.pretrained and not options.resume:
        report = load_pretrained_backbone(model, options.pretrained)
        say(
            f"pretrained backbone: {len(report['loaded'])} tensors loaded, "
            f"{len(report['skipped'])} skipped (classifier, replaced last block)"
        )
    if options.init and not options.resume:
        then = init_from_checkpoint(model, options.init, dataset)
        say(
            f"initial weights from {options.init} (epoch {then['epoch']}, "
            f"{then['config']['crop_px']} px; this run {config.crop_px} px)"
        )
    return model


def _set_up(options: TrainOptions, processes: Processes, device: torch.device) -> TrainingRun:
    """Everything the loop needs: data, network, optimizer, schedule, loader."""
    say = (lambda text: print(text, file=sys.stderr)) if processes.is_main else (lambda _: None)
    runtime.tune_glibc_malloc()
    runtime.set_threads(options.threads)
    torch.manual_seed(options.seed)
    dataset = rdata.open_dataset(options.data)
    train_records, val_records = run_data.split_train_val(dataset, options)
    config = get_config(options.model, num_classes=len(dataset.classes), **options.model_overrides)
    amp_dtype = runtime.autocast_dtype(device, cpu_bf16=options.bf16)
    if device.type == "cpu" and options.bf16 and amp_dtype is None:
        say(
            "this CPU has no native bfloat16 (AVX-512 BF16 or AMX), where float32 is faster: "
            "training in float32"
        )
    ckpt = None
    if options.epochs is None and not options.resume:
        options.epochs = DEFAULT_EPOCHS
    if options.resume:
        last_path = Path(options.out) / "last.pt"
        ckpt = load_checkpoint(last_path)
        if options.epochs is None:  # a bare --resume continues the run's own schedule
            options.epochs = ckpt["options"].get("epochs", DEFAULT_EPOCHS)
        check_resume(options, ckpt["options"], epochs_done=ckpt["epoch"], path=last_path)
        check_classes(ckpt["class_names"], dataset, last_path)
        config = resumed_config(config, ckpt, last_path, model_name=options.model)

    net = _initial_network(options, config, dataset, say)
    net = runtime.prepare_model(net, device, channels_last=options.channels_last)
    optimizer = torch.optim.AdamW(
        net.parameters(), lr=options.lr, weight_decay=options.weight_decay
    )

    sampler, cache, loader = run_data.training_loader(
        options,
        processes,
        device,
        dataset=dataset,
        train_records=train_records,
        val_records=val_records,
        config=config,
    )
    steps_per_epoch = math.ceil(len(loader) / options.accum_steps)
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer, warmup_cosine(steps_per_epoch * options.epochs, options.warmup_frac)
    )
    scaler = torch.amp.GradScaler(device.type, enabled=amp_dtype == torch.float16)
    return TrainingRun(
        options=options,
        processes=processes,
        dataset=dataset,
        train_records=train_records,
        val_records=val_records,
        config=config,
        device=device,
        amp_dtype=amp_dtype,
        net=net,
        model=net,
        optimizer=optimizer,
        scheduler=scheduler,
        scaler=scaler,
        sampler=sampler,
        loader=loader,
        cache=cache,
        checkpoint=ckpt,
    )


def _resume(run: TrainingRun) -> None:
    """Load the weights, optimizer, schedule and history of the run's ``last.pt``."""
    ckpt = run.checkpoint
    run.net.load_state_dict(ckpt["model"])
    run.optimizer.load_state_dict(ckpt["optimizer"])
    run.scheduler.load_state_dict(ckpt["scheduler"])
    if ckpt.get("scaler"):
        run.scaler.load_state_dict(ckpt["scaler"])
    run.start_epoch, run.best_val = ckpt["epoch"], ckpt["best_val_accuracy"]
    run.history = list(ckpt["history"])


def _announce(run: TrainingRun) -> None:
    """Write options.json and the metrics so far (rank 0), and say what the run will do."""
    options = run.options
    if run.processes.is_main:
        options_text = json.dumps(dataclasses.asdict(options), indent=2) + "\n"
        write_text(run.out / "options.json", options_text)
        # The metrics file is rewritten from the checkpoint's history: no duplicate or lost lines.
        write_text(run.out / "metrics.jsonl", "".join(json.dumps(h) + "\n" for h in run.history))
    val_waters = sorted({r.condition for r in run.val_records})
    validating = (
        f"validating on {len(run.val_records)} clips of {', '.join(val_waters)}"
        if run.val_records
        else "no validation"
    )
    epochs = (
        f"epochs {run.start_epoch + 1}-{options.epochs}"
        if run.start_epoch < options.epochs
        else f"all {options.epochs} epochs already done (a larger --epochs continues it)"
    )
    where = f"device {run.device}"
    if run.processes.distributed:
        per_rank = options.batch_size // run.processes.world_size
        where = (
            f"{run.processes.world_size} processes on {run.device.type} (each batch of "
            f"{options.batch_size}: {per_rank} per process)"
        )
    run.say(
        f"training {options.model} ({sum(p.numel() for p in run.net.parameters()):,} parameters) "
        f"on {len(run.train_records)} clips, {validating}; {where}, "
        f"precision {run.amp_dtype or torch.float32}; {epochs}"
    )


def _train_epoch(run: TrainingRun, epoch: int) -> dict:
    """One epoch and its validation; returns its metrics line."""
    t0 = time.perf_counter()
    run.sampler.set_epoch(epoch)
    distributed.log_samples(run.sampler, run.processes, epoch)
    torch.manual_seed(epoch_generator_seed(run.options.seed, epoch, run.processes.rank))
    stats = train_one_epoch(
        run.model,
        run.loader,
        run.optimizer,
        run.scheduler,
        device=run.device,
        amp_dtype=run.amp_dtype,
        scaler=run.scaler,
        accum_steps=run.options.accum_steps,
        progress=run.options.progress and run.processes.is_main,
        epoch=epoch,
        processes=run.processes,
    )
    distributed.share_buffers(run.net, run.processes)
    val_acc = validate(
        run.net,
        run.val_records,
        config=run.config,
        device=run.device,
        amp_dtype=run.amp_dtype,
        workers=run.options.workers,
        cache=run.cache,
        processes=run.processes,
    )
    validating = bool(run.val_records)
    improved = val_acc > run.best_val if validating else True  # no validation: latest is best
    if improved and validating:
        run.best_val = val_acc
    return {
        "epoch": epoch,
        **stats,
        "val_accuracy": val_acc if validating else None,
        "lr": run.scheduler.get_last_lr()[0],
        "epoch_time_s": time.perf_counter() - t0,
        "clips_per_s": len(run.train_records) / max(stats["compute_time_s"], 1e-9),
        "best": improved,
    }


def _save_epoch(run: TrainingRun, line: dict) -> None:
    """Refuse broken weights (every rank), then write best.pt, last.pt, metrics (rank 0)."""
    epoch = line["epoch"]
    run.history.append(line)
    model_state = {k: v.detach().cpu().contiguous() for k, v in run.net.state_dict().items()}
    broken = non_finite_tensors(model_state)
    if broken:
        raise TrainingDiverged(
            f"training diverged: after epoch {epoch} {len(broken)} weight tensors hold NaN or "
            f"infinite values (first {broken[0]}); this epoch was not saved. "
            f"{restart_advice(run.amp_dtype)}"
        )
    if run.processes.is_main:
        state = {
            "format": CHECKPOINT_FORMAT,
            "config": run.config.to_dict(),
            "class_names": list(run.dataset.classes),
            "options": dataclasses.asdict(run.options),
            "epoch": epoch,
            "best_val_accuracy": run.best_val,
        }
        if line["best"]:  # best first: a kill between the two writes only repeats this epoch
            atomic_torch_save(
                {**state, "model": model_state, "val_accuracy": line["val_accuracy"]},
                run.out / "best.pt",
            )
        atomic_torch_save(
            {
                **state,
                "model": model_state,
                "optimizer": run.optimizer.state_dict(),
                "scheduler": run.scheduler.state_dict(),
                "scaler": run.scaler.state_dict() if run.scaler.is_enabled() else None,
                "history": run.history,
            },
            run.out / "last.pt",
        )
        with open(run.out / "metrics.jsonl", "a") as f:
            f.write(json.dumps(line) + "\n")
    val_text = f"{line['val_accuracy']:.3f}" if run.val_records else "-"
    run.say(
        f"epoch {epoch}/{run.options.epochs}: loss {line['train_loss']:.4f} train acc "
        f"{line['train_accuracy']:.3f} val acc {val_text} ({line['epoch_time_s']:.1f} s)"
        f"{' *' if line['best'] else ''}"
    )


def train(options: TrainOptions) -> dict:
    """Run (or resume) training as ``options`` say, on this process and the others torchrun
    started with it; returns a summary of the run."""
    options.validate()
    check_model_flags(options)
    processes = distributed.from_environment()
    distributed.check_batch_splits(options.batch_size, processes)
    check_run_folder(options)
    device = distributed.pick_device(processes, options.device)
    distributed.start(processes, device)
    finished = False
    try:
        run = _set_up(options, processes, device)
        if run.checkpoint is not None:
            _resume(run)
        run.model = distributed.wrap(run.net, processes, device)
        _announce(run)
        last_epoch = options.epochs
        if options.stop_after is not None:
            last_epoch = min(options.epochs, options.stop_after)
        for epoch in range(run.start_epoch + 1, last_epoch + 1):
            _save_epoch(run, _train_epoch(run, epoch))
        finished = True
    finally:
        distributed.stop(processes, wait=finished)
    return {
        "out": str(run.out),
        "epochs_done": run.history[-1]["epoch"] if run.history else run.start_epoch,
        "best_val_accuracy": run.best_val,
        "history": run.history,
        "rank": processes.rank,
    }
