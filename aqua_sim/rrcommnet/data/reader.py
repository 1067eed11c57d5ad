"""The trainer's reader of a generated dataset, on the one definition of its layout
(:mod:`aqua_sim.dataset.format`): the class index, and each split's annotation list joined with
its metadata. Both lists are read and must agree, so a half-written or hand-edited dataset fails
here with the file named, not later in training.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path

from aqua_sim.dataset import format as fmt
from aqua_sim.dataset.format import DatasetError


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
    info_path = root / fmt.DATASET_JSON
    if not info_path.is_file():
        raise DatasetError(f"{info_path} is missing: {root} is not a dataset made by generate.py")
    try:
        info = json.loads(info_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DatasetError(f"cannot read {info_path}: {exc}") from exc
    if not isinstance(info, dict):
        raise DatasetError(f"{info_path} must hold a JSON object")
    classes = read_class_index(root / fmt.CLASS_IND)
    listed = info.get("classes")  # names, or objects with a "label" (generate.py writes those)
    if isinstance(listed, list) and listed:
        labels = tuple(c.get("label") if isinstance(c, dict) else c for c in listed)
        if labels != classes:
            raise DatasetError(
                f"classes in {info_path} {list(labels)} differ from "
                f"{root / fmt.CLASS_IND} {list(classes)}"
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


def read_split(root: Path, split: str, classes: Sequence[str]) -> list[ClipRecord]:
    """Join ``annotations/{split}.txt`` with ``{split}/metadata.jsonl``; they must agree."""
    fmt.check_split(split)
    ann_path = fmt.annotation_path(root, split)
    meta_path = fmt.metadata_path(root, split)
    annotations = fmt.read_annotations(ann_path)
    if not meta_path.is_file():
        raise DatasetError(f"{meta_path} is missing")

    records = []
    for line_no, line in enumerate(meta_path.read_text(encoding="utf-8").splitlines(), 1):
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
                f"{where}: label {label!r} / label_id {label_id} disagree with {fmt.CLASS_IND}"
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


def read_class_index(path: Path) -> tuple[str, ...]:
    """The class index of ``path`` (:func:`aqua_sim.dataset.format.read_class_index`), which a
    classifier needs at least two classes of."""
    names = fmt.read_class_index(path)
    if len(names) < 2:
        raise DatasetError(f"{path} lists {len(names)} classes; at least 2 are needed")
    return names
