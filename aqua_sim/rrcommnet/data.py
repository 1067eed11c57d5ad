"""Read a generated gesture dataset, decode its clips and turn them into network inputs.

The layout is the one ``generate.py`` writes (see the dataset issue): ``dataset.json``,
``classInd.txt`` ("1 BATTERY_LOW", 1-based), ``annotations/{split}.txt``
("train/NN_CLASS/<clip>.mp4 <label_id>", 0-based) and ``{split}/metadata.jsonl`` (file_name
relative to the split folder, label, label_id, condition, frames, ...). Both lists are read and
must agree, so a half-written or hand-edited dataset fails here with the file named, not later.

Clips are decoded with PyAV, straight to a small working size (short side
``crop_px / 0.875``, e.g. 128 px for 112 px crops, as the 3D-CNN recipes resize before
cropping), which keeps decoding cheap enough for DataLoader workers on a CPU. Transforms are
pure functions on ``[T, 3, H, W]`` float tensors plus thin callable classes that hold their
parameters. Randomness is a function of ``(seed, epoch, clip index)`` only, so an epoch draws
the same windows, crops and flips whatever the number of workers or a resume.

Horizontal flips: a mirror image turns "yaw left" into "yaw right", so a flip is applied only
to a message that is mirror-safe (its mirror image is the same message: ``YES``, ``NO``,
``ASCEND``, ``DESCEND``) or that has a mirror partner in the class list (``*_LEFT`` <->
``*_RIGHT``, the label is swapped). Every other message is taken to be direction-sensitive
(``COLLECT_DATA``, ``FOLLOW_ME``, ``DANGER`` turn one way) and is never flipped in training; at
test time the flipped half of the 10 crops has its scores permuted through the same partner
map (see ``mirror_permutation``).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path

import av
import numpy as np
import torch
import torch.nn.functional as F
from av.video.reformatter import VideoReformatter
from torch.utils.data import Dataset, Sampler

from aqua_sim.rrcommnet.model import INPUT_NORMS, TEMPORAL_SAMPLINGS

# Kinetics models of 3D-ResNets-PyTorch take pixels in [0, 255] minus this mean, no std
# division; the same convention keeps pretrained weights usable and is harmless from scratch.
PIXEL_MEAN = (114.7748, 107.7354, 99.4750)
PIXEL_STD = (1.0, 1.0, 1.0)
CROP_SCALES = (1.0, 0.875, 0.75, 0.66)  # of the short side (Wang et al.'s multi-scale crop)
TEST_RESIZE_RATIO = 0.875  # crop_px / working short side, e.g. 112 / 128
CLIP_STD_FLOOR = 1.0  # pixel levels of 255: a flat clip is not amplified into pure noise
MIRROR_SAFE_MESSAGES = frozenset({"YES", "NO", "ASCEND", "DESCEND"})
SPLITS = ("train", "test")


class DatasetError(ValueError):
    """The dataset on disk is missing, inconsistent or unreadable; the message names the file."""


class VideoDecodeError(DatasetError):
    """A clip cannot be decoded or has fewer frames than its metadata says."""


@dataclasses.dataclass(frozen=True)
class ClipRecord:
    """One labelled clip of a split, as the annotation list and metadata describe it."""

    path: Path  # absolute path of the MP4
    rel_path: str  # as in annotations/{split}.txt, e.g. "train/03_DANGER/x.mp4"
    label_id: int  # 0-based
    label: str
    condition: str
    frames: int


@dataclasses.dataclass(frozen=True)
class GestureDataset:
    """A generated dataset: its classes (in classInd.txt order) and dataset.json."""

    root: Path
    classes: tuple[str, ...]
    info: dict

    def split(self, name: str) -> list[ClipRecord]:
        return read_split(self.root, name, self.classes)


def open_dataset(root: str | Path) -> GestureDataset:
    """Check that ``root`` is a generated dataset and read its class list."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"dataset folder not found: {root}")
    info_path = root / "dataset.json"
    if not info_path.is_file():
        raise DatasetError(f"{info_path} is missing: {root} is not a dataset made by generate.py")
    try:
        info = json.loads(info_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DatasetError(f"cannot read {info_path}: {exc}") from exc
    if not isinstance(info, dict):
        raise DatasetError(f"{info_path} must hold a JSON object")
    classes = read_class_index(root / "classInd.txt")
    listed = info.get("classes")  # names, or objects with a "label" (generate.py writes those)
    if isinstance(listed, list) and listed:
        labels = tuple(c.get("label") if isinstance(c, dict) else c for c in listed)
        if labels != classes:
            raise DatasetError(
                f"classes in {info_path} {list(labels)} differ from "
                f"{root / 'classInd.txt'} {list(classes)}"
            )
    return GestureDataset(root=root, classes=classes, info=info)


def water_summary(info: dict, condition: str) -> str:
    """One line on the water a clip was rendered in, from ``dataset.json``'s conditions: family,
    Jerlov water type and turbidity, camera distance range (m) and robot colour, the knobs that
    most change how hard a water is to read. Empty when the dataset does not record them."""
    config = info.get("config") or {}
    c = (config.get("conditions") or {}).get(condition)
    if not isinstance(c, dict):
        return ""
    parts = [str(c.get("family", ""))]
    visibility = c.get("visibility") or {}
    if "jerlov_type" in visibility:
        parts.append(f"Jerlov {visibility['jerlov_type']}")
    if "turbidity_scale" in visibility:
        parts.append(f"turbidity x{float(visibility['turbidity_scale']):.2f}")
    distance = (c.get("camera") or {}).get("distance_m")
    if isinstance(distance, list | tuple) and len(distance) == 2:
        parts.append(f"camera {float(distance[0]):.1f}-{float(distance[1]):.1f} m")
    colour = (c.get("robot") or {}).get("colour")
    if config.get("robot_colour") == "per-clip":
        parts.append("robot colour per clip")
    elif colour:
        parts.append(f"{colour} robot")
    return ", ".join(p for p in parts if p)


def select_conditions(
    records: Sequence[ClipRecord], conditions: Sequence[str], *, source: str
) -> list[ClipRecord]:
    """The records rendered in ``conditions`` (water ids), in their order in ``records``.

    An id that no record has is refused with the ids there are, so a typo cannot silently
    shrink a test set; ``source`` names the split's metadata file in that message.
    """
    present = sorted({r.condition for r in records})
    if not conditions:
        raise DatasetError(f"no condition ids given; {source} has: {', '.join(present)}")
    unknown = [c for c in conditions if c not in present]
    if unknown:
        raise DatasetError(
            f"no clip of {source} is in condition(s) {', '.join(unknown)}; "
            f"its conditions are: {', '.join(present)}"
        )
    wanted = set(conditions)
    return [r for r in records if r.condition in wanted]


def read_class_index(path: Path) -> tuple[str, ...]:
    """``classInd.txt``: lines "1 NAME" ... numbered from 1 without gaps."""
    if not path.is_file():
        raise DatasetError(f"{path} is missing")
    names = []
    for line_no, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        parts = line.split()
        if len(parts) != 2 or not parts[0].isdigit() or int(parts[0]) != len(names) + 1:
            raise DatasetError(f"{path}:{line_no}: expected '{len(names) + 1} NAME', got {line!r}")
        names.append(parts[1])
    if len(names) < 2:
        raise DatasetError(f"{path} lists {len(names)} classes; at least 2 are needed")
    if len(set(names)) != len(names):
        raise DatasetError(f"{path} lists a class twice")
    return tuple(names)


def read_split(root: Path, split: str, classes: Sequence[str]) -> list[ClipRecord]:
    """Join ``annotations/{split}.txt`` with ``{split}/metadata.jsonl``; they must agree."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    ann_path = root / "annotations" / f"{split}.txt"
    meta_path = root / split / "metadata.jsonl"
    for p in (ann_path, meta_path):
        if not p.is_file():
            raise DatasetError(f"{p} is missing")
    annotations: dict[str, int] = {}
    for line_no, line in enumerate(ann_path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        parts = line.rsplit(maxsplit=1)
        if len(parts) != 2 or not parts[1].lstrip("-").isdigit():
            raise DatasetError(f"{ann_path}:{line_no}: expected '<path> <label_id>', got {line!r}")
        annotations[parts[0]] = int(parts[1])

    records = []
    for line_no, line in enumerate(meta_path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        where = f"{meta_path}:{line_no}"
        try:
            entry = json.loads(line)
            file_name, label_id = str(entry["file_name"]), int(entry["label_id"])
            label, frames = str(entry["label"]), int(entry["frames"])
            condition = str(entry.get("condition", ""))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise DatasetError(f"{where}: bad metadata line ({exc})") from exc
        rel_path = f"{split}/{file_name}"
        if not 0 <= label_id < len(classes) or classes[label_id] != label:
            raise DatasetError(
                f"{where}: label {label!r} / label_id {label_id} disagree with classInd.txt"
            )
        if annotations.pop(rel_path, None) != label_id:
            raise DatasetError(f"{where}: {rel_path} with label_id {label_id} is not in {ann_path}")
        if frames < 1:
            raise DatasetError(f"{where}: frames must be positive, got {frames}")
        path = root / rel_path
        if not path.is_file():
            raise DatasetError(f"{path} is listed in {meta_path} but missing")
        records.append(ClipRecord(path, rel_path, label_id, label, condition, frames))
    if annotations:
        extra = next(iter(annotations))
        raise DatasetError(
            f"{ann_path} lists {len(annotations)} clips not in {meta_path}, e.g. {extra}"
        )
    if not records:
        raise DatasetError(f"{meta_path} lists no clips")
    return records


# ---------------------------------------------------------------------------------------------
# Decoding.


def working_size(width: int, height: int, crop_px: int) -> tuple[int, int]:
    """Frame size (w, h) to decode to: short side ``crop_px / 0.875``, aspect kept.

    Never larger than the source, unless the source is smaller than a crop: then its short
    side is scaled up to ``crop_px``.
    """
    short = min(width, height)
    target = max(crop_px, min(short, int(round(crop_px / TEST_RESIZE_RATIO))))
    scale = target / short
    return max(crop_px, int(round(width * scale))), max(crop_px, int(round(height * scale)))


def decode_all_frames(path: Path, *, crop_px: int) -> np.ndarray:
    """Every frame of ``path`` at working size, uint8 ``[n, h, w, 3]`` (clips without metadata)."""
    return decode_frames(path, None, crop_px=crop_px)


def decode_frames(path: Path, indices: np.ndarray | None, *, crop_px: int) -> np.ndarray:
    """Frames ``indices`` of ``path`` (any order, repeats; None: all), uint8 ``[n, h, w, 3]``.

    Decodes sequentially up to the last index needed (clips are one GOP long, so seeking would
    not help), resizing each kept frame in libswscale to the working size.
    """
    if indices is not None:
        indices = np.asarray(indices, dtype=np.int64)
    wanted = None if indices is None else set(indices.tolist())
    last = None if indices is None else int(indices.max())
    kept: dict[int, np.ndarray] = {}
    decoded = 0
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise VideoDecodeError(f"{path} has no video stream")
            stream = container.streams.video[0]
            stream.thread_count = 1  # one DataLoader worker per core already
            # Our own single-threaded scaler: swscale's default thread pool, once made in a
            # parent, deadlocks DataLoader workers forked from it.
            scaler = VideoReformatter()
            size = None
            for i, frame in enumerate(container.decode(stream)):
                decoded = i + 1
                if size is None:
                    size = working_size(frame.width, frame.height, crop_px)
                if wanted is None or i in wanted:
                    kept[i] = scaler.reformat(
                        frame,
                        width=size[0],
                        height=size[1],
                        format="rgb24",
                        interpolation="AREA",
                        threads=1,
                    ).to_ndarray()
                if last is not None and i >= last:
                    break
    except av.FFmpegError as exc:
        raise VideoDecodeError(f"cannot decode {path}: {exc}") from exc
    if indices is None:
        if not kept:
            raise VideoDecodeError(f"{path} holds no decodable frame")
        return np.stack([kept[i] for i in range(decoded)])
    if last not in kept:
        raise VideoDecodeError(
            f"{path} decodes to {decoded} frames, frame {last} needed (metadata says more)"
        )
    return np.stack([kept[i] for i in indices.tolist()])


def training_window(clip_frames: int, *, num_frames: int, frame_step: int, rng) -> np.ndarray:
    """A random window of ``num_frames * frame_step`` source frames, every ``frame_step``-th.

    Clips shorter than the window loop (frame indices wrap around), as the clip is one gesture.
    """
    span = num_frames * frame_step
    start = int(rng.integers(0, max(clip_frames - span, 0) + 1))
    return (start + np.arange(0, span, frame_step)) % clip_frames


def whole_clip_frames(
    clip_frames: int, *, num_frames: int, rng=None, phase: float = 0.5
) -> np.ndarray:
    """``num_frames`` frames spread over the whole clip: one per equal segment, in order.

    With ``rng`` a random frame of each segment (training), without it the frame at ``phase``
    (0 <= phase < 1) of each segment, by default the middle one (test).
    A clip shorter than ``num_frames`` repeats frames, which keeps time order.
    """
    if not 0.0 <= phase < 1.0:
        raise ValueError(f"phase must be in [0, 1), got {phase}")
    edges = np.linspace(0.0, clip_frames, num_frames + 1)
    offsets = phase if rng is None else rng.random(num_frames)
    positions = edges[:-1] + offsets * np.diff(edges)
    return np.minimum(positions.astype(np.int64), clip_frames - 1)


def training_indices(
    clip_frames: int, *, num_frames: int, frame_step: int, sampling: str, rng
) -> np.ndarray:
    """The source frames of one training input under ``sampling`` (model.TEMPORAL_SAMPLINGS)."""
    if sampling == "window":
        return training_window(clip_frames, num_frames=num_frames, frame_step=frame_step, rng=rng)
    if sampling == "whole":
        return whole_clip_frames(clip_frames, num_frames=num_frames, rng=rng)
    raise _unknown_sampling(sampling)


def _unknown_sampling(sampling: str) -> ValueError:
    return ValueError(f"unknown temporal_sampling {sampling!r}; choose one of {TEMPORAL_SAMPLINGS}")


def check_test_phases(sampling: str, phases: int) -> None:
    """Refuse a ``phases`` count that ``test_chunks`` cannot honour under ``sampling``."""
    if isinstance(phases, bool) or not isinstance(phases, int) or phases < 1:
        raise ValueError(f"phases must be a whole number >= 1, got {phases!r}")
    if phases != 1 and sampling != "whole":
        raise ValueError(
            "phases apply to models trained with temporal_sampling 'whole' (--temporal-sampling "
            f"whole); this one uses {sampling!r}, whose windows already cover every frame"
        )


def test_chunks(
    clip_frames: int,
    *,
    num_frames: int,
    frame_step: int,
    sampling: str = "window",
    phases: int = 1,
) -> list[np.ndarray]:
    """The inputs that cover a clip at test time, as source frame indices.

    ``window``: the whole clip as consecutive windows, the last aligned to the clip's end; a
    clip shorter than one window gives one looped window. ``whole``: ``phases`` inputs, input
    k the frame at (k + 0.5) / phases of each of ``num_frames`` equal segments (one input, the
    middle frames, by default; more phases see more of every segment, as windows see every
    frame). ``phases`` applies to ``whole`` only.
    """
    check_test_phases(sampling, phases)
    if sampling == "whole":
        return [
            whole_clip_frames(clip_frames, num_frames=num_frames, phase=(k + 0.5) / phases)
            for k in range(phases)
        ]
    if sampling != "window":
        raise _unknown_sampling(sampling)
    span = num_frames * frame_step
    if clip_frames <= span:
        return [np.arange(0, span, frame_step) % clip_frames]
    starts = list(range(0, clip_frames - span + 1, span))
    if starts[-1] + span < clip_frames:
        starts.append(clip_frames - span)
    return [s + np.arange(0, span, frame_step) for s in starts]


def model_test_chunks(clip_frames: int, config, *, phases: int = 1) -> list[np.ndarray]:
    """``test_chunks`` with the frames, step and sampling a model config (``RRCommNetConfig``)
    says, so validation and the test protocol read the same inputs."""
    return test_chunks(
        clip_frames,
        num_frames=config.num_frames,
        frame_step=config.frame_step,
        sampling=config.temporal_sampling,
        phases=phases,
    )


# ---------------------------------------------------------------------------------------------
# Transforms: pure functions on [T, 3, H, W] float tensors.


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
    lake, a turbid estuary) then looks as contrasty as a clear one (RESULTS.md).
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


def color_jitter(clip: torch.Tensor, *, strength: float, rng) -> torch.Tensor:
    """One random water tint for the whole clip: contrast about its mean, per-channel gain and a
    brightness offset, each up to ``strength`` (0.4: gains 0.6-1.4, offsets +-0.4 x 64 levels).

    Why: a model trained on 20 waters can key on the water's colour instead of the robot's
    motion (RESULTS.md); varying the tint per clip takes that shortcut away. Pixels in [0, 255].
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
        color_jitter: float = 0.0,
        input_norm: str = "dataset",
    ):
        self.crop_px, self.scales, self.color_jitter = crop_px, tuple(scales), color_jitter
        self.input_norm = input_norm

    def __call__(self, frames: np.ndarray, *, rng, flip: bool) -> torch.Tensor:
        clip = to_tensor(frames)
        top, left, size = multiscale_crop_box(*clip.shape[-2:], scales=self.scales, rng=rng)
        clip = resize(crop(clip, top=top, left=left, size=size), size_px=self.crop_px)
        if self.color_jitter > 0:  # drawn after the crop: with it off, crops are unchanged
            clip = color_jitter(clip, strength=self.color_jitter, rng=rng)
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


# ---------------------------------------------------------------------------------------------
# Datasets and sampler.


class EpochSampler(Sampler):
    """Yields ``(epoch, index)`` keys in an order drawn from ``(seed, epoch)``; set the epoch."""

    def __init__(self, size: int, *, seed: int, shuffle: bool = True):
        self.size, self.seed, self.shuffle, self.epoch = size, seed, shuffle, 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return self.size

    def __iter__(self):
        order = np.arange(self.size)
        if self.shuffle:
            order = np.random.default_rng([self.seed, self.epoch, 0]).permutation(self.size)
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
        color_jitter: float = 0.0,
        input_norm: str = "dataset",
        temporal_sampling: str = "window",
    ):
        self.records = list(records)
        self.num_frames, self.frame_step = num_frames, frame_step
        self.temporal_sampling = temporal_sampling
        self.crop_px, self.seed, self.cache = crop_px, seed, cache
        self.partners = mirror_partners(classes) if flip else [None] * len(classes)
        self.transform = TrainTransform(
            crop_px=crop_px, scales=crop_scales, color_jitter=color_jitter, input_norm=input_norm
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
