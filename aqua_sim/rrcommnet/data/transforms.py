"""Transforms: pure functions on ``[T, 3, H, W]`` float tensors, thin callable classes that hold
their parameters, and the mirror map of the class list.

Horizontal flips: a mirror image turns "yaw left" into "yaw right", so a flip is applied only
to a message that is mirror-safe (its mirror image is the same message: ``YES``, ``NO``,
``ASCEND``, ``DESCEND``) or that has a mirror partner in the class list (``*_LEFT`` <->
``*_RIGHT``, the label is swapped). Every other message is taken to be direction-sensitive
(``COLLECT_DATA``, ``FOLLOW_ME``, ``DANGER`` turn one way) and is never flipped in training; at
test time the flipped half of the 10 crops has its scores permuted through the same partner
map (see ``mirror_permutation``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from aqua_sim.rrcommnet.model import INPUT_NORMS

# Kinetics models of 3D-ResNets-PyTorch take pixels in [0, 255] minus this mean, no std
# division; the same convention keeps pretrained weights usable and is harmless from scratch.
PIXEL_MEAN = (114.7748, 107.7354, 99.4750)
PIXEL_STD = (1.0, 1.0, 1.0)
CROP_SCALES = (1.0, 0.875, 0.75, 0.66)  # of the short side (Wang et al.'s multi-scale crop)
CLIP_STD_FLOOR = 1.0  # pixel levels of 255: a flat clip is not amplified into pure noise
MIRROR_SAFE_MESSAGES = frozenset({"YES", "NO", "ASCEND", "DESCEND"})
SPLITS = ("train", "test")


def to_tensor(frames: np.ndarray | torch.Tensor) -> torch.Tensor:
    """uint8 ``[T, H, W, 3]`` -> float32 ``[T, 3, H, W]`` in [0, 255]."""
    frames = torch.as_tensor(frames)
    return frames.permute(0, 3, 1, 2).float()


def crop(clip: torch.Tensor, *, top: int, left: int, size: int) -> torch.Tensor:
    return clip[..., top : top + size, left : left + size]


def resize(clip: torch.Tensor, *, size_px: int) -> torch.Tensor:
    """Square resize of every frame (bilinear, antialiased when shrinking)."""
    if clip.shape[-2:] == (size_px, size_px):
        return clip
    return F.interpolate(
        clip, size=(size_px, size_px), mode="bilinear", antialias=True, align_corners=False
    )


def hflip(clip: torch.Tensor) -> torch.Tensor:
    return clip.flip(-1)


def normalize(clip: torch.Tensor, *, mean=PIXEL_MEAN, std=PIXEL_STD) -> torch.Tensor:
    m = torch.tensor(mean, dtype=clip.dtype).view(3, 1, 1)
    s = torch.tensor(std, dtype=clip.dtype).view(3, 1, 1)
    return (clip - m) / s


def standardize(clip: torch.Tensor, *, std_floor: float = CLIP_STD_FLOOR) -> torch.Tensor:
    """Each colour channel of each input to zero mean, unit std over its frames and pixels.

    ``[..., T, 3, H, W]``: the statistics are taken per leading index (one per crop of a
    10-crop batch) and channel. Why: a water's colour cast and contrast are constants of a
    clip, so removing them leaves the robot and its motion; a dim, low-contrast water (a tannin
    lake, a turbid estuary) then looks as contrasty as a clear one.
    """
    dims = (-4, -2, -1)
    mean = clip.mean(dim=dims, keepdim=True)
    std = clip.std(dim=dims, keepdim=True, correction=0).clamp_min(std_floor)
    return (clip - mean) / std


def normalize_input(clip: torch.Tensor, input_norm: str) -> torch.Tensor:
    """Normalise a network input the way ``input_norm`` (one of INPUT_NORMS) says."""
    if input_norm == "dataset":
        return normalize(clip)
    if input_norm == "clip":
        return standardize(clip)
    raise ValueError(f"unknown input_norm {input_norm!r}; choose one of {INPUT_NORMS}")


def multiscale_crop_box(
    height: int, width: int, *, scales=CROP_SCALES, rng
) -> tuple[int, int, int]:
    """(top, left, size) of a square crop: side a random scale of the short side, random place."""
    size = max(1, int(round(min(height, width) * float(rng.choice(scales)))))
    top = int(rng.integers(0, height - size + 1))
    left = int(rng.integers(0, width - size + 1))
    return top, left, size


def five_crop_boxes(height: int, width: int, *, size: int) -> list[tuple[int, int]]:
    """(top, left) of the four corner crops and the centre crop."""
    if size > min(height, width):
        raise ValueError(f"crop {size} px does not fit a {width}x{height} frame")
    bottom, right = height - size, width - size
    return [(0, 0), (0, right), (bottom, 0), (bottom, right), (bottom // 2, right // 2)]


def ten_crop(clip: torch.Tensor, *, size: int, mirrored: bool = True) -> torch.Tensor:
    """``[T, 3, H, W]`` -> ``[10, T, 3, size, size]``: corners + centre, then the same flipped
    (``mirrored=False``: the first five only, ``[5, T, 3, size, size]``)."""
    boxes = five_crop_boxes(*clip.shape[-2:], size=size)
    crops = [crop(clip, top=top, left=left, size=size) for top, left in boxes]
    stacked = torch.stack(crops)
    return torch.cat([stacked, hflip(stacked)]) if mirrored else stacked


def colour_jitter(clip: torch.Tensor, *, strength: float, rng) -> torch.Tensor:
    """One random water tint for the whole clip: contrast about its mean, per-channel gain and a
    brightness offset, each up to ``strength`` (0.4: gains 0.6-1.4, offsets +-0.4 x 64 levels).

    Why: a model trained on 20 waters can key on the water's colour instead of the robot's
    motion; varying the tint per clip takes that shortcut away. Pixels in [0, 255].
    """
    u = strength * rng.uniform(-1.0, 1.0, size=5)  # contrast, R, G, B gains, brightness
    gains = torch.tensor(1.0 + u[1:4], dtype=clip.dtype).view(3, 1, 1)
    mean = clip.mean()
    clip = (clip - mean) * float(1.0 + u[0]) + mean
    return (clip * gains + 64.0 * float(u[4])).clamp_(0.0, 255.0)


class TrainTransform:
    """Multi-scale random crop, resize to ``crop_px``, optional flip and tint, normalise."""

    def __init__(
        self,
        *,
        crop_px: int,
        scales=CROP_SCALES,
        colour_jitter: float = 0.0,
        input_norm: str = "dataset",
    ):
        self.crop_px, self.scales, self.colour_jitter = crop_px, tuple(scales), colour_jitter
        self.input_norm = input_norm

    def __call__(self, frames: np.ndarray, *, rng, flip: bool) -> torch.Tensor:
        clip = to_tensor(frames)
        top, left, size = multiscale_crop_box(*clip.shape[-2:], scales=self.scales, rng=rng)
        clip = resize(crop(clip, top=top, left=left, size=size), size_px=self.crop_px)
        if self.colour_jitter > 0:  # drawn after the crop: with it off, crops are unchanged
            clip = colour_jitter(clip, strength=self.colour_jitter, rng=rng)
        return normalize_input(hflip(clip) if flip else clip, self.input_norm)


class CenterCropTransform:
    """Centre crop of ``crop_px`` from the working-size frames, normalised (validation)."""

    def __init__(self, *, crop_px: int, input_norm: str = "dataset"):
        self.crop_px, self.input_norm = crop_px, input_norm

    def __call__(self, frames: np.ndarray | torch.Tensor) -> torch.Tensor:
        clip = to_tensor(frames)
        top, left = five_crop_boxes(*clip.shape[-2:], size=self.crop_px)[4]
        return normalize_input(crop(clip, top=top, left=left, size=self.crop_px), self.input_norm)


# Test crops per window: the paper's 10 (corners, centre and their mirror images), or the 5
# unmirrored ones, for a model that never saw some messages mirrored in training.
TEST_CROPS = (10, 5)


class TenCropTransform:
    """The paper's test input: 10 crops of ``crop_px``, normalised, ``[10, T, 3, s, s]``
    (``crops=5``: without the mirror images, ``[5, T, 3, s, s]``)."""

    def __init__(self, *, crop_px: int, input_norm: str = "dataset", crops: int = 10):
        if crops not in TEST_CROPS:
            raise ValueError(f"crops must be one of {TEST_CROPS}, got {crops!r}")
        self.crop_px, self.input_norm, self.mirrored = crop_px, input_norm, crops == 10

    def __call__(self, frames: np.ndarray | torch.Tensor) -> torch.Tensor:
        clip = ten_crop(to_tensor(frames), size=self.crop_px, mirrored=self.mirrored)
        return normalize_input(clip, self.input_norm)


# ---------------------------------------------------------------------------------------------
# Mirror handling.


def mirror_partners(
    classes: Sequence[str], *, mirror_safe=MIRROR_SAFE_MESSAGES
) -> list[int | None]:
    """For each class: the class its mirror image shows (itself or a partner), or None."""
    index = {name: i for i, name in enumerate(classes)}
    partners: list[int | None] = []
    for i, name in enumerate(classes):
        swapped = "_".join({"LEFT": "RIGHT", "RIGHT": "LEFT"}.get(t, t) for t in name.split("_"))
        if name in mirror_safe:
            partners.append(i)
        elif swapped != name and swapped in index:
            partners.append(index[swapped])
        else:
            partners.append(None)
    return partners


def mirror_permutation(classes: Sequence[str]) -> list[int]:
    """Score permutation for flipped crops: scores of a mirror image credit the partner class.

    Classes without a partner (direction-sensitive, never flipped in training) map to
    themselves, so for a class list without left/right pairs this is the identity and the
    10-crop protocol is exactly the paper's.
    """
    return [i if p is None else p for i, p in enumerate(mirror_partners(classes))]
