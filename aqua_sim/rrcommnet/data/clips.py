"""The torch side of the data: the epoch sampler, the in-memory frame cache, and the training
and evaluation ``Dataset``s. A sample's randomness is a function of ``(seed, epoch, clip index)``
only, so an epoch draws the same windows, crops and flips whatever the number of workers or a
resume.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset, Sampler

from aqua_sim.rrcommnet.data.decode import decode_frames, working_size
from aqua_sim.rrcommnet.data.reader import ClipRecord
from aqua_sim.rrcommnet.data.sampling import training_indices
from aqua_sim.rrcommnet.data.transforms import CROP_SCALES, TrainTransform, mirror_partners


class EpochSampler(Sampler):
    """Yields ``(epoch, index)`` keys in an order drawn from ``(seed, epoch)``; set the epoch.

    With ``num_shards`` processes training together, shard ``shard`` takes every
    ``num_shards``-th key of that same order, starting at its own: the shards of an epoch are
    disjoint and together the whole epoch, and the order (so every sample's randomness) is
    the same whatever the number of processes. An order that does not split evenly is padded
    with its first keys, so that every process takes as many steps (DDP needs that).
    """

    def __init__(
        self, size: int, *, seed: int, shuffle: bool = True, shard: int = 0, num_shards: int = 1
    ):
        if not 0 <= shard < num_shards:
            raise ValueError(f"shard {shard} of {num_shards}: expected 0 <= shard < num_shards")
        self.size, self.seed, self.shuffle, self.epoch = size, seed, shuffle, 0
        self.shard, self.num_shards = shard, num_shards

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return math.ceil(self.size / self.num_shards)

    def __iter__(self):
        order = np.arange(self.size)
        if self.shuffle:
            order = np.random.default_rng([self.seed, self.epoch, 0]).permutation(self.size)
        if self.num_shards > 1:
            padded = len(self) * self.num_shards
            order = np.resize(order, padded)[self.shard :: self.num_shards]  # resize repeats
        return iter([(self.epoch, int(i)) for i in order])


class FrameCache:
    """Decoded clips at working size kept in memory, so later epochs skip decoding.

    Each process holds its own (with DataLoader workers, every worker fills one), so it is
    meant for ``workers=0``: on a 2-core machine decoding once and training in the main process
    beats a decoding worker that competes with the training step for the cores. About
    ``frames x w x h x 3`` bytes per clip, e.g. 1.3 GB for 300 clips of 210 frames at 91 x 73.
    """

    def __init__(self, *, crop_px: int):
        self.crop_px = crop_px
        self._clips: dict[Path, np.ndarray] = {}

    def frames(self, record: ClipRecord) -> np.ndarray:
        clip = self._clips.get(record.path)
        if clip is None:
            clip = decode_frames(record.path, np.arange(record.frames), crop_px=self.crop_px)
            self._clips[record.path] = clip
        return clip

    @property
    def nbytes(self) -> int:
        return sum(c.nbytes for c in self._clips.values())

    @staticmethod
    def expected_nbytes(
        records: Sequence[ClipRecord], *, width: int, height: int, crop_px: int
    ) -> int:
        """Bytes the cache will hold once ``records`` (of ``width`` x ``height`` video) are in."""
        w, h = working_size(width, height, crop_px)
        return sum(r.frames for r in records) * w * h * 3


class TrainClips(Dataset):
    """Training samples: random frames (a window or the whole clip), multi-scale crop and
    mirror-aware flip per clip."""

    def __init__(
        self,
        records: Sequence[ClipRecord],
        classes: Sequence[str],
        *,
        num_frames: int,
        frame_step: int,
        crop_px: int,
        seed: int,
        flip: bool = True,
        cache: FrameCache | None = None,
        crop_scales: Sequence[float] = CROP_SCALES,
        colour_jitter: float = 0.0,
        input_norm: str = "dataset",
        temporal_sampling: str = "window",
    ):
        self.records = list(records)
        self.num_frames, self.frame_step = num_frames, frame_step
        self.temporal_sampling = temporal_sampling
        self.crop_px, self.seed, self.cache = crop_px, seed, cache
        self.partners = mirror_partners(classes) if flip else [None] * len(classes)
        self.transform = TrainTransform(
            crop_px=crop_px, scales=crop_scales, colour_jitter=colour_jitter, input_norm=input_norm
        )

    @classmethod
    def for_model(
        cls, records: Sequence[ClipRecord], classes: Sequence[str], config, **augmentation
    ) -> TrainClips:
        """Samples shaped as a model config (``RRCommNetConfig``) says: its frames, sampling,
        crop size and input normalisation; ``augmentation`` holds the other arguments."""
        return cls(
            records,
            classes,
            num_frames=config.num_frames,
            frame_step=config.frame_step,
            crop_px=config.crop_px,
            input_norm=config.input_norm,
            temporal_sampling=config.temporal_sampling,
            **augmentation,
        )

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, key: tuple[int, int]) -> tuple[torch.Tensor, int]:
        epoch, index = key
        record = self.records[index]
        rng = np.random.default_rng([self.seed, epoch, index, 1])
        indices = training_indices(
            record.frames,
            num_frames=self.num_frames,
            frame_step=self.frame_step,
            sampling=self.temporal_sampling,
            rng=rng,
        )
        if self.cache is None:
            frames = decode_frames(record.path, indices, crop_px=self.crop_px)
        else:
            frames = self.cache.frames(record)[indices]
        partner = self.partners[record.label_id]
        # Drawn for every clip, so the crop that follows is the same with flipping on or off.
        flip = bool(rng.random() < 0.5) and partner is not None
        label = partner if flip else record.label_id
        return self.transform(frames, rng=rng, flip=flip), label


class WholeClips(Dataset):
    """Evaluation samples: every frame of a clip at working size, uint8 ``[n, h, w, 3]``."""

    def __init__(
        self, records: Sequence[ClipRecord], *, crop_px: int, cache: FrameCache | None = None
    ):
        self.records, self.crop_px, self.cache = list(records), crop_px, cache

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, index: int) -> tuple[torch.Tensor, int, int]:
        record = self.records[index]
        if self.cache is None:
            frames = decode_frames(record.path, np.arange(record.frames), crop_px=self.crop_px)
        else:
            frames = self.cache.frames(record)
        return torch.from_numpy(frames), record.label_id, index


def loader_generator() -> torch.Generator:
    """A DataLoader's own generator: samples draw from ``(seed, epoch, index)`` only, and
    without it every new loader iterator takes a number from the global torch RNG, which
    dropout and the BERT masks use (a resumed run with persistent workers would drift)."""
    return torch.Generator().manual_seed(0)


def worker_init(_worker_id: int) -> None:
    """One thread per DataLoader worker: the workers share the cores with the training step."""
    torch.set_num_threads(1)
