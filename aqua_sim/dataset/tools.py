"""Tools on a finished dataset: validate it, export it to frame folders, preview one clip.

``validate`` decodes every video and checks it against the metadata, the annotation lists, the
class index, the ground truth, the ``SHA256SUMS`` listing and the dataset card's labels.
``export_frames`` writes the frame-folder layout of the original RRCommNet and
Late-Temporal-BERT trainers (``<clip>/img_00001.jpg`` and split files of
``<clip_dir> <num_frames> <label>``). ``preview`` renders one clip exactly as the dataset
would and lays its frames out on a contact sheet.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from pathlib import Path

import numpy as np

from aqua_sim.dataset import card, files, video
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset.format import DatasetError
from aqua_sim.dataset.plan import DEFAULT_MIN_VISIBILITY
from aqua_sim.io import atomic_open, write_bytes, write_text

# -- validate -----------------------------------------------------------------------------


@dataclasses.dataclass
class ValidationReport:
    out_dir: Path
    clips: int = 0
    frames: int = 0
    checksummed: int = 0  # files whose SHA-256 was checked against SHA256SUMS
    refused: int = 0  # clips the flight or visibility check refused (refused.jsonl)
    problems: list[str] = dataclasses.field(default_factory=list)
    warnings: list[str] = dataclasses.field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def _load_description(out_dir: Path) -> dict:
    path = out_dir / fmt.DATASET_JSON
    if not out_dir.is_dir():
        raise DatasetError(f"{out_dir}: no such folder")
    if not path.is_file():
        raise DatasetError(f"{out_dir}: no {fmt.DATASET_JSON}; not an aqua-sim dataset")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: not valid JSON ({exc})") from None


def validate_dataset(out_dir: str | os.PathLike, *, decode: bool = True) -> ValidationReport:
    """Check every file of a dataset; ``decode`` decodes every frame of every video."""
    out_dir = Path(out_dir)
    description = _load_description(out_dir)
    report = ValidationReport(out_dir)
    from aqua_sim.dataset.conversations_run import run_validate_hook

    if run_validate_hook(out_dir, description, report, decode=decode):  # conversation clips
        _check_checksums(out_dir, report)
        return report
    problem = report.problems.append
    labels = [c["label"] for c in description["classes"]]
    try:
        if list(fmt.read_class_index(out_dir / fmt.CLASS_IND)) != list(labels):
            problem(f"{fmt.CLASS_IND} does not list the classes of {fmt.DATASET_JSON}")
    except (OSError, ValueError) as exc:
        problem(f"{fmt.CLASS_IND}: {exc}")
    width, height, fps = description["width"], description["height"], description["fps"]
    layers = description.get("layers", [])
    refused, bad = fmt.read_records(out_dir / fmt.REFUSED)
    if bad:
        problem(f"{fmt.REFUSED}: {bad} unreadable line(s)")
    report.refused = len(refused)
    for split, info in description["splits"].items():
        if info["clips"] == 0:
            continue
        meta = out_dir / split / fmt.METADATA
        records, bad = fmt.read_records(meta)
        if not meta.is_file():
            problem(f"{split}/{fmt.METADATA} is missing")
        if bad:
            problem(f"{split}/{fmt.METADATA}: {bad} unreadable line(s)")
        refused_here = {r["clip_id"] for r in refused if r.get("split") == split}
        both = refused_here & {r["clip_id"] for r in records}
        if both:
            problem(f"{split}: {', '.join(sorted(both))} both in {fmt.METADATA} and {fmt.REFUSED}")
        if len(records) + len(refused_here) != info["clips"]:
            problem(
                f"{split}: {len(records)} of {info['clips']} clips in {fmt.METADATA} and "
                f"{len(refused_here)} in {fmt.REFUSED} (incomplete run? rerun the same generate "
                "command)"
            )
        listed = set()
        for record in records:
            listed.add(record["file_name"])
            _check_clip(
                out_dir, split, record, labels, (width, height, fps), layers, decode, report
            )
        annotations = out_dir / "annotations" / f"{split}.txt"
        expected = fmt.annotation_lines(split, records)
        if not annotations.is_file():
            problem(f"annotations/{split}.txt is missing")
        elif annotations.read_text(encoding="utf-8") != expected:
            problem(f"annotations/{split}.txt does not match {split}/{fmt.METADATA}")
        for mp4 in sorted((out_dir / split).glob("*/*.mp4")):
            name = mp4.relative_to(out_dir / split).as_posix()
            if name not in listed:
                problem(f"{split}/{name} is not in {fmt.METADATA} (left by an interrupted run?)")
    _check_checksums(out_dir, report)
    _check_card(out_dir, labels, report)
    leftovers = [p for p in out_dir.rglob(".*.tmp")]
    if leftovers:
        report.warnings.append(
            f"{len(leftovers)} temporary file(s) from an interrupted run "
            "(the next generate run removes them)"
        )
    return report


def check_video(out_dir: Path, split: str, record: dict, geometry, decode: bool, report) -> bool:
    """One clip's video against its record and the dataset's (width, height, fps): present,
    decodable, its frame count, size, codec and rate; False when missing or undecodable."""
    problem = report.problems.append
    width, height, fps = geometry
    name = f"{split}/{record['file_name']}"
    path = out_dir / split / record["file_name"]
    if not path.is_file():
        problem(f"{name}: missing")
        return False
    report.clips += 1
    try:
        info = video.probe(path)
        count = video.count_frames(path, decode=decode)
    except Exception as exc:  # noqa: BLE001 - any decoder error is a problem with this file
        problem(f"{name}: does not decode ({type(exc).__name__}: {exc})")
        return False
    report.frames += count
    if count != record.get("frames"):
        counted = "frames decoded" if decode else "video packets"
        problem(f"{name}: {count} {counted}, metadata says {record.get('frames')} frames")
    if (info["width"], info["height"]) != (width, height):
        problem(f"{name}: {info['width']}x{info['height']}, dataset is {width}x{height}")
    if info["codec"] != "h264" or info["pix_fmt"] != video.PIX_FMT:
        problem(f"{name}: {info['codec']} {info['pix_fmt']}, expected h264 {video.PIX_FMT}")
    if info["fps"] is None or abs(info["fps"] - fps) > 1e-3:
        problem(f"{name}: {info['fps']} frames/s, dataset is {fps}")
    return True


def _check_checksums(out_dir: Path, report: ValidationReport) -> None:
    """Every clip file against ``SHA256SUMS``: changed, missing and unlisted files."""
    path = out_dir / fmt.CHECKSUMS
    if not path.is_file():
        report.warnings.append(
            f"no {fmt.CHECKSUMS}: the run that made this dataset did not finish, or predates "
            "it; rerun the same generate command to finish it and write the listing"
        )
        return
    try:
        listed = files.read_checksums(path)
    except (OSError, ValueError) as exc:
        report.problems.append(f"{fmt.CHECKSUMS}: {exc}")
        return
    on_disk = {
        p.relative_to(out_dir).as_posix()
        for pattern in ("train/*/*.mp4", "test/*/*.mp4", "ground_truth/*.npz", "layers/*.npz")
        for p in out_dir.glob(pattern)
    }
    for name, digest in sorted(listed.items()):
        if name not in on_disk:
            report.problems.append(f"{name}: listed in {fmt.CHECKSUMS} but missing")
        elif files.file_sha256(out_dir / name) != digest:
            report.problems.append(
                f"{name}: its SHA-256 differs from {fmt.CHECKSUMS} (changed since generated)"
            )
    for name in sorted(on_disk - listed.keys()):
        report.problems.append(f"{name}: not listed in {fmt.CHECKSUMS}")
    report.checksummed = len(listed)


def _check_card(out_dir: Path, labels: list[str], report: ValidationReport) -> None:
    """The dataset card's ``label`` names must be the class index, in its order (other edits
    of the card, e.g. before publishing it, are the owner's)."""
    path = out_dir / fmt.DATASET_CARD
    if not path.is_file():
        report.warnings.append(
            f"no {fmt.DATASET_CARD} (dataset card): `datasets.load_dataset` gives `label` as a "
            "string; rerun the same generate command to write it"
        )
        return
    try:
        names = card.card_class_names(path.read_text(encoding="utf-8"), source=str(path))
    except DatasetError as exc:
        report.problems.append(str(exc))
        return
    if names != list(labels):
        report.problems.append(
            f"{fmt.DATASET_CARD}: its label names differ from {fmt.CLASS_IND} "
            f"({len(names)} names, {len(labels)} classes)"
        )


def _check_clip(out_dir, split, record, labels, geometry, layers, decode, report) -> None:
    problem = report.problems.append
    name = f"{split}/{record['file_name']}"
    label_id, label = record.get("label_id"), record.get("label")
    if (
        not isinstance(label_id, int)
        or not 0 <= label_id < len(labels)
        or labels[label_id] != label
    ):
        problem(f"{name}: label {label!r} / label_id {label_id!r} disagree with classInd.txt")
    else:
        folder = fmt.class_folder(label_id + 1, label, len(labels))
        if not record["file_name"].startswith(folder + "/"):
            problem(f"{name}: not in the class folder {folder}")
    if record.get("split") != split:
        problem(f"{name}: metadata says split {record.get('split')!r}")
    if not check_video(out_dir, split, record, geometry, decode, report):
        return
    truth = out_dir / "ground_truth" / f"{record['clip_id']}.npz"
    try:
        arrays = files.read_npz(truth)
        for line in fmt.truth_problems(arrays, fmt.CLIP_TRUTH_KEYS, record.get("frames")):
            problem(f"ground_truth/{truth.name}: {line}")
        if "t" in arrays and np.any(np.diff(arrays["t"]) <= 0):
            problem(f"ground_truth/{truth.name}: t is not increasing")
    except Exception as exc:  # noqa: BLE001
        problem(f"ground_truth/{truth.name}: cannot be read ({type(exc).__name__}: {exc})")
    if layers:
        layer_path = out_dir / "layers" / f"{record['clip_id']}.npz"
        try:
            decoded = files.decode_layers(layer_path)
            for key in (
                "depth_m" if "depth" in layers else None,
                "mask" if "mask" in layers else None,
            ):
                if key is None:
                    continue
                shape = decoded[key].shape if key in decoded else None
                if shape != (record.get("frames"), geometry[1], geometry[0]):
                    problem(f"layers/{layer_path.name}: {key} shape {shape}")
        except Exception as exc:  # noqa: BLE001
            problem(f"layers/{layer_path.name}: cannot be read ({type(exc).__name__}: {exc})")


# -- export to frame folders ----------------------------------------------------------------

FRAME_PATTERN = "img_{:05d}.jpg"  # 1-based, as the trainers' "img_%05d.jpg"
SPLIT_FILES = {
    "train": ("train_split1.txt", "train_rgb_split1.txt"),
    "test": ("val_split1.txt", "val_rgb_split1.txt"),
}


def export_frames(
    out_dir: str | os.PathLike, dest: str | os.PathLike, *, quality: int = 95
) -> tuple[int, int]:
    """Write ``dest/rrcomm_frames/<clip>/img_00001.jpg`` ... and ``dest/settings/rrcomm/``.

    The split files hold ``<clip_dir> <num_frames> <label_id>`` lines; ``train_split1.txt``
    and ``val_split1.txt`` (the test split) are the names RRCommNet's trainer reads,
    ``*_rgb_split1.txt`` the same lists under Late-Temporal-BERT's names. A clip folder appears
    only once all its frames are written, so the export resumes after an interruption.
    Returns (clips exported now, clips in the export).
    """
    out_dir, dest = Path(out_dir), Path(dest)
    description = _load_description(out_dir)
    if not 1 <= int(quality) <= 100:
        raise DatasetError(f"JPEG quality {quality} must be from 1 to 100")
    frames_dir = dest / "rrcomm_frames"
    frames_dir.mkdir(parents=True, exist_ok=True)
    for stale in frames_dir.glob(".*.tmp"):
        shutil.rmtree(stale, ignore_errors=True)
    exported = total = 0
    for split, info in description["splits"].items():
        if info["clips"] == 0:
            continue
        records, _ = fmt.read_records(out_dir / split / fmt.METADATA)
        lines = []
        for record in sorted(records, key=lambda r: r["clip_id"]):
            clip_dir = frames_dir / record["clip_id"]
            if not clip_dir.is_dir():
                tmp = frames_dir / f".{record['clip_id']}.{os.getpid()}.tmp"
                tmp.mkdir()
                count = 0
                for count, rgb in enumerate(
                    video.iter_frames(out_dir / split / record["file_name"]), start=1
                ):
                    (tmp / FRAME_PATTERN.format(count)).write_bytes(files.encode_jpeg(rgb, quality))
                if count != record["frames"]:
                    shutil.rmtree(tmp)
                    raise DatasetError(
                        f"{split}/{record['file_name']}: decoded {count} frames, "
                        f"metadata says {record['frames']}; run validate"
                    )
                os.replace(tmp, clip_dir)
                exported += 1
            lines.append(f"{record['clip_id']} {record['frames']} {record['label_id']}\n")
            total += 1
        for name in SPLIT_FILES[split]:
            write_text(dest / "settings" / "rrcomm" / name, "".join(lines))
    shutil.copyfile(out_dir / fmt.CLASS_IND, dest / fmt.CLASS_IND)
    return exported, total


# -- preview --------------------------------------------------------------------------------


def contact_sheet(
    frames: np.ndarray, *, fps: float, columns: int = 4, tiles: int = 12, title: str = ""
) -> np.ndarray:
    """Evenly spaced frames of a clip on one RGB image, each stamped with its time."""
    import cv2

    n = len(frames)
    picks = np.unique(np.linspace(0, n - 1, min(tiles, n)).round().astype(int))
    h, w = frames.shape[1:3]
    rows = -(-len(picks) // columns)
    bar = 24 if title else 0
    sheet = np.full((bar + rows * (h + 2), columns * (w + 2), 3), 255, np.uint8)
    scale = max(0.35, w / 640)
    if title:
        cv2.putText(sheet, title, (4, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    for k, i in enumerate(picks):
        r, c = divmod(k, columns)
        tile = frames[i].copy()
        cv2.putText(
            tile,
            f"{i / fps:.1f} s",
            (4, h - 6),
            cv2.FONT_HERSHEY_SIMPLEX,
            scale,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
        y, x = bar + r * (h + 2) + 1, c * (w + 2) + 1
        sheet[y : y + h, x : x + w] = tile
    return sheet


def write_png(path: Path, rgb: np.ndarray) -> None:
    import cv2

    ok, png = cv2.imencode(".png", rgb[..., ::-1])
    if not ok:
        raise RuntimeError("OpenCV could not encode the contact sheet")
    with atomic_open(path, "wb") as f:
        f.write(png.tobytes())


def preview_clip(
    message: str,
    *,
    condition: str | None = None,
    out_dir: str | os.PathLike = "preview",
    seed: int = 0,
    instance: int = 0,
    size=(320, 256),
    fps: float = 30.0,
    robot_colour: str = "condition",
    min_visibility: float = DEFAULT_MIN_VISIBILITY,
) -> dict[str, Path]:
    """Render one clip exactly as ``generate`` would (same seeds) and its contact sheet."""
    from aqua_sim.dataset.plan import check_int, check_size, plan_jobs, resolve_inputs
    from aqua_sim.dataset.worker import make_renderer, render_clip

    width, height = check_size(size)
    seed = check_int("seed", seed, 0, 2**63 - 1)
    fps = float(video.frame_rate(float(fps)))
    all_gestures, gestures, conditions = resolve_inputs(
        [message], [condition] if condition else None, 0, seed
    )
    job = plan_jobs(
        gestures,
        conditions[:1],
        instances=instance + 1,
        seed=seed,
        num_classes=len(all_gestures),
        robot_colour=robot_colour,
    )[instance]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "video": out_dir / f"{job.clip_id}.mp4",
        "ground_truth": out_dir / f"{job.clip_id}.npz",
        "sheet": out_dir / f"{job.clip_id}.png",
    }
    renderer = make_renderer(
        conditions[0], width=width, height=height, layers=(), seed=job.scene_seed
    )
    try:
        output = render_clip(
            job, gestures[0], conditions[0], renderer, fps=fps, min_visibility=min_visibility
        )
    finally:
        renderer.close()
    write_bytes(paths["ground_truth"], output.files.ground_truth)
    write_bytes(paths["video"], output.files.video)
    frames = video.read_frames(paths["video"])
    write_png(paths["sheet"], contact_sheet(frames, fps=fps, title=f"{job.clip_id}  seed {seed}"))
    return paths
