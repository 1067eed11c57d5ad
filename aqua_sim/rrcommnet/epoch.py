"""One epoch of a run: its torch seed, the training pass (optimizer steps with gradient
accumulation, autocast and DDP's gradient averaging, stopped when the loss stops being finite)
under the warm-up-cosine schedule, and the validation pass that picks ``best.pt``."""

from __future__ import annotations

import contextlib
import math
import time
import warnings

import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader
from tqdm import tqdm

from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import distributed, runtime
from aqua_sim.rrcommnet.distributed import Processes
from aqua_sim.rrcommnet.model import RRCommNetConfig


class TrainingDiverged(ValueError):
    """The training loss became NaN or infinite; the epoch in progress is not saved."""


def restart_advice(amp_dtype) -> str:
    """The end of a divergence message: what to change before starting again."""
    return "Start again with a lower --lr" + (" or without --bf16" if amp_dtype else "")


def warmup_cosine(total_steps: int, warmup_frac: float):
    """LR multiplier per optimizer step: linear warm-up, then cosine decay to zero."""
    warmup = max(1, int(round(total_steps * warmup_frac)))

    def factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress = min(1.0, (step - warmup) / max(1, total_steps - warmup))
        return 0.5 * (1.0 + math.cos(math.pi * progress))

    return factor


def epoch_generator_seed(seed: int, epoch: int, rank: int = 0) -> int:
    """Torch seed of one epoch (dropout, BERT masks) on one rank, a pure function of the run
    seed; rank 0's is what a single process uses."""
    entropy = [seed, epoch, 3] if rank == 0 else [seed, epoch, 3, rank]
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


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
    processes: Processes = distributed.ONE_PROCESS,
) -> dict:
    """One pass over the loader; returns loss and accuracy over all ranks, and timing."""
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
        stepping = (i + 1) % accum_steps == 0 or i + 1 == num_batches
        # DDP averages gradients at the backward of the group's last batch only.
        local = processes.distributed and not stepping
        with model.no_sync() if local else contextlib.nullcontext():
            with runtime.autocast(device, amp_dtype):
                logits = model(clips)
                loss = F.cross_entropy(logits.float(), labels)
            loss_value = float(loss.detach())  # the one host sync of the step
            right = int((logits.argmax(1) == labels).sum())
            batch = len(labels)
            if processes.distributed:  # every rank sees the same figures, and stops alike
                loss_sum, right, batch = distributed.all_sum(
                    [loss_value * batch, right, batch], processes, device
                )
                loss_value, right, batch = loss_sum / batch, int(right), int(batch)
            if not math.isfinite(loss_value):
                raise TrainingDiverged(
                    f"training diverged: the loss became {loss_value:g} at epoch {epoch}, batch "
                    f"{i + 1} of {num_batches} ({amp_dtype or torch.float32}); nothing of this "
                    f"epoch was saved, so last.pt and best.pt hold earlier epochs only. "
                    f"{restart_advice(amp_dtype)}"
                )
            scaler.scale(loss / group).backward()
        if stepping:
            scaler.step(optimizer)
            scaler.update()
            optimizer.zero_grad(set_to_none=True)
            with warnings.catch_warnings():
                # A float16 step the gradient scaler skips (inf gradients, as at its first
                # scale) still counts in the schedule, which spans the steps planned.
                warnings.filterwarnings(
                    "ignore", "Detected call of `lr_scheduler.step", UserWarning
                )
                scheduler.step()
            steps += 1
        step_time_s += time.perf_counter() - t0
        total_loss += loss_value * batch
        correct += right
        seen += batch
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
    model,
    records,
    *,
    config: RRCommNetConfig,
    device,
    amp_dtype,
    workers: int,
    cache=None,
    processes: Processes = distributed.ONE_PROCESS,
) -> float:
    """Accuracy over ``records``: centre crop of every test input of a clip, scores averaged.
    With several processes each scores every world_size-th clip and the counts are summed."""
    if not records:
        return float("nan")
    model.eval()
    share = records[processes.rank :: processes.world_size]
    loader = DataLoader(
        rdata.WholeClips(share, crop_px=config.crop_px, cache=cache),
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
    correct, total = distributed.all_sum([correct, len(share)], processes, device)
    return correct / total
