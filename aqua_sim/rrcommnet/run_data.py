"""The data of a training run: which clips train and which validate, the ``--cache-frames``
cache (checked against the memory available first), and the loader that deals each process its
share of every epoch."""

from __future__ import annotations

import sys

import numpy as np
import torch
from torch.utils.data import DataLoader

from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import runtime
from aqua_sim.rrcommnet.distributed import Processes
from aqua_sim.rrcommnet.model import RRCommNetConfig
from aqua_sim.rrcommnet.options import TrainOptions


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


def check_cache_fits(dataset, records, *, crop_px: int, copies: int = 1) -> None:
    """Before any clip is decoded: say what ``--cache-frames`` will hold (``copies`` times: one
    per process of this machine), and refuse it when that exceeds the memory available now (an
    out-of-memory kill would come only after the first epoch's decoding, many minutes in)."""
    width, height = dataset.info.get("width"), dataset.info.get("height")
    if not (isinstance(width, int) and isinstance(height, int)):
        return  # not written by generate.py: the frame size is not known before decoding
    need = copies * rdata.FrameCache.expected_nbytes(
        records, width=width, height=height, crop_px=crop_px
    )
    free = runtime.available_memory_bytes()
    where = f"{len(records)} clips of {dataset.root} at {crop_px} px"
    if copies > 1:
        where += f", once in each of {copies} processes"
    if free is not None and need > free:
        raise ValueError(
            f"--cache-frames: the decoded frames of {where} need about {_size(need)}, but "
            f"{_size(free)} is available; drop --cache-frames (--no-cache-frames over a "
            "recipe's; and decode every epoch with --workers 1) or use a smaller --crop-px"
        )
    free_text = f", {_size(free)} available" if free is not None else ""
    print(f"--cache-frames: {where} take about {_size(need)}{free_text}", file=sys.stderr)


def _size(nbytes: int) -> str:
    return f"{nbytes / 1e9:.1f} GB" if nbytes >= 1e8 else f"{nbytes / 1e6:.1f} MB"


def training_loader(
    options: TrainOptions,
    processes: Processes,
    device: torch.device,
    *,
    dataset: rdata.GestureDataset,
    train_records: list,
    val_records: list,
    config: RRCommNetConfig,
) -> tuple[rdata.EpochSampler, rdata.FrameCache | None, DataLoader]:
    """The epoch sampler (this process's shard of every epoch's order), the frame cache (None
    without ``--cache-frames``; it holds the validation clips too) and the training loader,
    whose batches are this process's ``batch_size / world_size`` clips."""
    sampler = rdata.EpochSampler(
        len(train_records),
        seed=options.seed,
        shard=processes.rank,
        num_shards=processes.world_size,
    )
    cache = None
    if options.cache_frames:
        if processes.is_main or processes.local_rank == 0:
            check_cache_fits(
                dataset,
                train_records + val_records,
                crop_px=config.crop_px,
                copies=processes.local_world_size,
            )
        cache = rdata.FrameCache(crop_px=config.crop_px)
    train_set = rdata.TrainClips.for_model(
        train_records,
        dataset.classes,
        config,
        seed=options.seed,
        flip=options.flip,
        cache=cache,
        crop_scales=options.crop_scales,
        colour_jitter=options.colour_jitter,
    )
    loader = DataLoader(
        train_set,
        batch_size=options.batch_size // processes.world_size,
        sampler=sampler,
        num_workers=options.workers,
        worker_init_fn=rdata.worker_init,
        generator=rdata.loader_generator(),
        persistent_workers=options.workers > 0,
        pin_memory=device.type == "cuda",
    )
    return sampler, cache, loader
