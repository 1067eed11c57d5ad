"""The dataset format: the one definition of the layout on disk, used by the writer
(``generate``), the checker (``validate``) and the trainer's reader (``rrcommnet.data``).

Layout of ``OUT/`` (docs/dataset.md is the reference)::

    dataset.json, classInd.txt              the description and the class index
    {train,test}/NN_CLASS/<clip>.mp4        the clips, one folder per class
    {train,test}/metadata.jsonl             one record per clip, sorted by clip id
    annotations/{train,test}.txt            "<split>/NN_CLASS/<clip>.mp4 <label_id>" lines
    ground_truth/<clip>.npz                 per-frame pose, setpoints, camera, box
    layers/<clip>.npz                       depth and mask (only with --layers)
    SHA256SUMS                              once every planned clip is in (``sha256sum -c``)
    README.md                               the Hugging Face dataset card (``card.py``)

``classInd.txt`` is UCF101's: ``1 BATTERY_LOW``, numbered from 1; ``label_id`` in records and
annotation lists counts from 0.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

from aqua_sim.io import write_text

FORMAT_VERSION = 1
SPLITS = ("train", "test")
LAYERS = ("depth", "mask")  # optional per-clip layers, in the order they are listed

DATASET_JSON = "dataset.json"
CLASS_IND = "classInd.txt"
METADATA = "metadata.jsonl"
ANNOTATIONS_DIR = "annotations"
GROUND_TRUTH_DIR = "ground_truth"
LAYERS_DIR = "layers"
CHECKSUMS = "SHA256SUMS"
#: Clips the flight or visibility check refused (not labelled, no files), one JSON line each:
#: their seeds decide it, so a rerun skips them and the dataset is complete without them.
REFUSED = "refused.jsonl"
DATASET_CARD = "README.md"  # read by ``datasets.load_dataset(OUT)``; see ``card``
LOCK_FILE = ".generate.lock"
VIDEO_SUFFIX = ".mp4"
# Entries of OUT that the generator owns; ``--overwrite`` removes exactly these.
OWNED_ENTRIES = (
    DATASET_JSON,
    CLASS_IND,
    CHECKSUMS,
    REFUSED,
    DATASET_CARD,
    *SPLITS,
    ANNOTATIONS_DIR,
    GROUND_TRUTH_DIR,
    LAYERS_DIR,
)
DEPTH_UNIT_M = 0.001  # the depth layer is stored as uint16 millimetres
DEPTH_MAX_M = 65.535  # 65535 mm: this far or farther, or no geometry (open water)


class DatasetError(ValueError):
    """A dataset request or folder aqua-sim refuses: bad arguments, an OUT it must not touch,
    or a dataset on disk that is missing, inconsistent or unreadable. The message names the
    file."""


#: Per-frame arrays of a clip's ``ground_truth/<clip>.npz``, one row a frame (docs/dataset.md).
CLIP_TRUTH_KEYS = (
    "t",
    "pos",
    "quat",
    "body_rates",
    "flipper_angles",
    "setpoint_quat",
    "camera_pos",
    "camera_quat",
    "bbox_xyxy",
    "robot_contrast_levels",
    "robot_visible_share",
    "robot_visible",
)
#: The same for a conversation clip (``generate --conversations``).
CONVERSATION_TRUTH_KEYS = (
    "t",
    "pos",
    "quat",
    "camera_pos",
    "camera_quat",
    "bbox_xyxy",
    "listener_qpos",
    "speaker_label_id",
    "listener_label_id",
    "gesturing",
)


def truth_problems(arrays, keys: Iterable[str], frames) -> list[str]:
    """What a clip's ground-truth arrays lack: each of ``keys`` missing or not ``frames`` rows."""
    problems = []
    for key in keys:
        if key not in arrays:
            problems.append(f"no {key!r}")
        elif len(arrays[key]) != frames:
            problems.append(f"{key} has {len(arrays[key])} rows, clip has {frames} frames")
    return problems


# -- paths -----------------------------------------------------------------------------------


def metadata_path(root: Path, split: str) -> Path:
    return root / split / METADATA


def annotation_path(root: Path, split: str) -> Path:
    return root / ANNOTATIONS_DIR / f"{split}.txt"


def ground_truth_path(root: Path, clip_id: str) -> Path:
    return root / GROUND_TRUTH_DIR / f"{clip_id}.npz"


def layers_path(root: Path, clip_id: str) -> Path:
    return root / LAYERS_DIR / f"{clip_id}.npz"


def sibling_ref(folder: str, clip_id: str) -> str:
    """A record's link to a per-clip file, relative to the split folder that holds the record."""
    return f"../{folder}/{clip_id}.npz"


def class_folder(class_index: int, label: str, num_classes: int) -> str:
    """``NN_CLASS`` with NN zero-padded so that sorted folder order is class order."""
    width = max(2, len(str(num_classes)))
    return f"{class_index:0{width}d}_{label}"


# -- class index -----------------------------------------------------------------------------


def class_index_text(labels: list[str]) -> str:
    """UCF101-style ``classInd.txt``: ``1 BATTERY_LOW`` ..., 1-based, in class order."""
    return "".join(f"{i} {label}\n" for i, label in enumerate(labels, start=1))


def read_class_index(path: Path) -> tuple[str, ...]:
    """``classInd.txt``: lines "1 NAME" ... numbered from 1 without gaps, no name twice."""
    if not path.is_file():
        raise DatasetError(f"{path} is missing")
    names: list[str] = []
    for line_no, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        parts = line.split()
        if len(parts) != 2 or not parts[0].isdigit() or int(parts[0]) != len(names) + 1:
            raise DatasetError(f"{path}:{line_no}: expected '{len(names) + 1} NAME', got {line!r}")
        names.append(parts[1])
    if len(set(names)) != len(names):
        raise DatasetError(f"{path} lists a class twice")
    return tuple(names)


# -- metadata records ------------------------------------------------------------------------


def record_line(record: dict) -> str:
    return json.dumps(record, allow_nan=False) + "\n"


def append_record(path: Path, record: dict) -> None:
    """Append one finished clip's line to ``metadata.jsonl`` and make it durable."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8", newline="\n") as f:
        f.write(record_line(record))
        f.flush()
        os.fsync(f.fileno())


def read_records(path: Path) -> tuple[list[dict], int]:
    """Records of a ``metadata.jsonl`` and how many lines were unreadable (a torn last line).

    Lenient, for resuming and checking; :func:`read_split_records` is the strict reader.
    """
    if not path.exists():
        return [], 0
    records, bad = [], 0
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            bad += 1
            continue
        if isinstance(record, dict) and "clip_id" in record and "file_name" in record:
            records.append(record)
        else:
            bad += 1
    return records, bad


def write_records(path: Path, records: Iterable[dict]) -> None:
    """Rewrite ``metadata.jsonl`` atomically, one record per clip, sorted by clip id."""
    unique = {r["clip_id"]: r for r in records}
    write_text(path, "".join(record_line(unique[k]) for k in sorted(unique)))


# -- annotation lists ------------------------------------------------------------------------


def annotation_lines(split: str, records: Iterable[dict]) -> str:
    """``train/NN_CLASS/<clip>.mp4 <label_id>`` lines (mmaction2 / PyTorchVideo lists)."""
    rows = sorted(records, key=lambda r: r["clip_id"])
    return "".join(f"{split}/{r['file_name']} {r['label_id']}\n" for r in rows)


def read_annotations(path: Path) -> dict[str, int]:
    """``{"<split>/NN_CLASS/<clip>.mp4": label_id}`` of an annotation list, strictly parsed."""
    if not path.is_file():
        raise DatasetError(f"{path} is missing")
    annotations: dict[str, int] = {}
    for line_no, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        parts = line.rsplit(maxsplit=1)
        if len(parts) != 2 or not parts[1].lstrip("-").isdigit():
            raise DatasetError(f"{path}:{line_no}: expected '<path> <label_id>', got {line!r}")
        annotations[parts[0]] = int(parts[1])
    return annotations


def check_split(split: str) -> str:
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    return split
