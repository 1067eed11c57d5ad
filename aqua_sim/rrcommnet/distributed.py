"""Training on several processes: ``torchrun`` starts one per device (or several on a CPU), and
they train one model with ``DistributedDataParallel``, gloo on CPUs, NCCL on CUDA.

The processes find each other through the variables torchrun sets (``RANK``, ``WORLD_SIZE``,
``LOCAL_RANK``, ``LOCAL_WORLD_SIZE``, ``MASTER_ADDR``, ``MASTER_PORT``); without them, or with
``WORLD_SIZE=1``, training is one plain process with no process group, exactly as before.
Each process ("rank") reads its own share of every epoch (``data.EpochSampler`` shards, of a
``--batch`` that :func:`check_batch_splits` sees split evenly; ``AQUA_SIM_SAMPLE_LOG`` records
them); gradients are averaged by DDP, and the loop's few scalars (loss, counts) by
:func:`all_sum`.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from datetime import timedelta
from pathlib import Path

import torch
import torch.distributed as dist

from aqua_sim.rrcommnet import runtime

# How long a rank waits at a collective for the others (rank 0 writing a checkpoint, a slow
# first epoch decoding every clip into the frame cache) before the run fails.
COLLECTIVE_TIMEOUT = timedelta(minutes=60)

# A folder: every rank appends the sample keys of each epoch it trains on to
# samples-rank<R>.jsonl there (for checking how the ranks shared the epochs).
SAMPLE_LOG_ENV = "AQUA_SIM_SAMPLE_LOG"


@dataclasses.dataclass(frozen=True)
class Processes:
    """This process's place among the training processes (one process: rank 0 of 1)."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    local_world_size: int = 1

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        """Rank 0 writes the run's files and prints; the others only train."""
        return self.rank == 0


ONE_PROCESS = Processes()


def from_environment(env: Mapping[str, str] = os.environ) -> Processes:
    """The processes torchrun describes in ``env``; one process when it describes none."""
    if "WORLD_SIZE" not in env:
        return ONE_PROCESS
    names = ("RANK", "WORLD_SIZE", "LOCAL_RANK", "LOCAL_WORLD_SIZE")
    try:
        values = {
            name: int(env.get(name, "1" if name == "LOCAL_WORLD_SIZE" else "0")) for name in names
        }
    except ValueError:
        shown = ", ".join(f"{n}={env.get(n)!r}" for n in names)
        raise ValueError(f"torchrun's environment is not whole numbers: {shown}") from None
    processes = Processes(
        rank=values["RANK"],
        world_size=values["WORLD_SIZE"],
        local_rank=values["LOCAL_RANK"],
        local_world_size=values["LOCAL_WORLD_SIZE"],
    )
    if not (0 <= processes.rank < processes.world_size and processes.local_rank >= 0):
        raise ValueError(f"torchrun's environment is inconsistent: {processes}")
    return processes


def check_batch_splits(batch_size: int, processes: Processes) -> None:
    """Refuse a ``--batch`` (of all processes together) that the processes cannot share evenly."""
    if batch_size % processes.world_size:
        raise ValueError(
            f"--batch {batch_size} is the batch of all {processes.world_size} processes "
            f"together and must split evenly among them: pass a multiple of "
            f"{processes.world_size}"
        )


def pick_device(processes: Processes, requested: str) -> torch.device:
    """``runtime.pick_device``, with each rank of a CUDA run on the GPU of its local rank."""
    device = runtime.pick_device(requested)
    if not processes.distributed or device.type != "cuda":
        return device
    if requested not in ("auto", "cuda"):
        raise ValueError(
            f"--device {requested} with torchrun: every process takes the GPU of its local rank "
            "(LOCAL_RANK); pass --device cuda (or auto), and CUDA_VISIBLE_DEVICES to choose GPUs"
        )
    if processes.local_rank >= torch.cuda.device_count():
        raise ValueError(
            f"local rank {processes.local_rank} has no GPU: this node has "
            f"{torch.cuda.device_count()}; start at most that many processes per node"
        )
    device = torch.device("cuda", processes.local_rank)
    torch.cuda.set_device(device)
    return device


def start(processes: Processes, device: torch.device) -> None:
    """Join the process group (waits for every rank): NCCL on CUDA, gloo on CPUs."""
    if not processes.distributed or dist.is_initialized():
        return
    backend = "nccl" if device.type == "cuda" else "gloo"
    dist.init_process_group(
        backend=backend,
        rank=processes.rank,
        world_size=processes.world_size,
        timeout=COLLECTIVE_TIMEOUT,
    )


def stop(processes: Processes, *, wait: bool = False) -> None:
    """Leave the process group. ``wait`` (a run that ended normally on every rank): first wait
    for every rank, so that none tears gloo down and exits while rank 0 still writes its
    checkpoint, which aborted a rank on exit ("terminate called without an active exception").
    After an error a rank leaves at once: a barrier could wait for a rank that died."""
    if processes.distributed and dist.is_initialized():
        if wait:
            dist.barrier()
        dist.destroy_process_group()


def wrap(model: torch.nn.Module, processes: Processes, device: torch.device) -> torch.nn.Module:
    """``model`` in ``DistributedDataParallel`` when there are several processes (rank 0's
    weights are broadcast to all), else ``model`` itself."""
    if not processes.distributed:
        return model
    from torch.nn.parallel import DistributedDataParallel

    device_ids = [device.index] if device.type == "cuda" else None
    return DistributedDataParallel(model, device_ids=device_ids)


def all_sum(values: Sequence[float], processes: Processes, device: torch.device) -> list[float]:
    """``values`` summed over all ranks (float64); ``values`` themselves with one process."""
    if not processes.distributed:
        return [float(v) for v in values]
    total = torch.tensor([float(v) for v in values], dtype=torch.float64, device=device)
    dist.all_reduce(total)
    return total.tolist()


def share_buffers(model: torch.nn.Module, processes: Processes) -> None:
    """Give every rank rank 0's buffers (BatchNorm running statistics, which each rank updates
    from its own batches), so that validation scores the network rank 0 saves."""
    if processes.distributed:
        for buffer in model.buffers():
            dist.broadcast(buffer, src=0)


def log_samples(sampler: Iterable, processes: Processes, epoch: int) -> None:
    """With ``AQUA_SIM_SAMPLE_LOG`` set, record the sample keys this rank trains on."""
    folder = os.environ.get(SAMPLE_LOG_ENV)
    if not folder:
        return
    Path(folder).mkdir(parents=True, exist_ok=True)
    line = {"epoch": epoch, "rank": processes.rank, "indices": [i for _, i in sampler]}
    with open(Path(folder) / f"samples-rank{processes.rank}.jsonl", "a") as f:
        f.write(json.dumps(line) + "\n")
