"""The Hugging Face dataset card (``OUT/README.md``) of a generated dataset.

``datasets.load_dataset(OUT)`` reads the card's YAML header. Without it the VideoFolder builder
infers every column from ``metadata.jsonl`` and ``label`` comes back as a plain string;
``class_encode_column`` would then number only the classes present in the subset. The header
declares the features, ``label`` among them as a ``ClassLabel`` with the names of
``classInd.txt`` in its order, so a loaded ``label`` equals the record's ``label_id`` whatever
messages the dataset holds. Features must name every column of a record (the builder drops
any it is not told about), so the list below follows ``worker.clip_record``; a test checks
that every key of a generated record is declared here.

``dataset_card`` is a pure function of the dataset description (``dataset.json``);
``card_class_names`` reads the label names back for ``validate``.
"""

from __future__ import annotations

import yaml

from aqua_sim.dataset import format as fmt

_FLOATS = {"list": "float64"}
# The columns of a metadata record (``file_name`` becomes the ``video`` column), in its order.
_VARIATION = [
    {"name": "time_scale", "dtype": "float64"},
    {"name": "amplitude", "dtype": "float64"},
    {"name": "start_rpy_rad", **_FLOATS},
    {"name": "start_lin_vel_m_s", **_FLOATS},
    {"name": "start_ang_vel_rad_s", **_FLOATS},
]
_FLIGHT = [  # sim.flight.FlightCheck.to_record()
    {"name": "worst_error_deg", "dtype": "float64"},
    {"name": "worst_segment", "dtype": "int64"},
    {"name": "duration_s", "dtype": "float64"},
    {"name": "nominal_duration_s", "dtype": "float64"},
    {"name": "duration_error_pct", "dtype": "float64"},
    {"name": "flown_as_written", "dtype": "bool"},
]
_COLUMNS = (
    ("clip_id", "string"),
    ("label", None),  # the ClassLabel, filled in from the description
    ("label_id", "int64"),
    ("message", "string"),
    ("condition", "string"),
    ("family", "string"),
    ("split", "string"),
    ("instance", "int64"),
    ("seed", "int64"),
    ("scene_seed", "int64"),
    ("master_seed", "int64"),
    ("variation", _VARIATION),
    ("fps", "float64"),
    ("frames", "int64"),
    ("duration_s", "float64"),
    ("width", "int64"),
    ("height", "int64"),
    ("truncated", "bool"),
    ("ground_truth", "string"),
    ("sim_warnings", "int64"),
    ("flight", _FLIGHT),
    ("visible_frames", "float64"),
    ("camera_distance_m", "float64"),
    ("camera_distance_scale", "float64"),
)
_CARD_HEADER = "---\n"


def features(description: dict) -> list[dict]:
    """The card's feature list (Hugging Face YAML form) for a dataset's records."""
    names = {str(c["label_id"]): c["label"] for c in description["classes"]}
    out = [{"name": "video", "dtype": "video"}]
    for name, dtype in _COLUMNS:
        if name == "label":
            out.append({"name": name, "dtype": {"class_label": {"names": names}}})
        elif isinstance(dtype, list):
            out.append({"name": name, "struct": [dict(f) for f in dtype]})
        else:
            out.append({"name": name, "dtype": dtype})
    if description.get("layers"):
        out.append({"name": "layers", "dtype": "string"})
    if description.get("config", {}).get("robot_colour", "condition") != "condition":
        out.append({"name": "robot_colour", "dtype": "string"})
    return out


def _size_category(clips: int) -> str:
    for limit, name in ((1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K")):
        if clips < limit:
            return name
    return "100K<n<1M"


def _header(description: dict) -> dict:
    splits = [s for s in fmt.SPLITS if description["splits"].get(s, {}).get("clips", 0) > 0]
    data_files = [
        {"split": s, "path": [f"{s}/{fmt.METADATA}", f"{s}/*/*{fmt.VIDEO_SUFFIX}"]} for s in splits
    ]
    return {
        "pretty_name": description["name"],
        "task_categories": ["video-classification"],
        "tags": ["synthetic", "underwater", "robotics", "gesture-recognition", "aqua-sim"],
        "size_categories": [_size_category(description["num_clips"])],
        "configs": [
            {"config_name": "default", "data_files": data_files, "features": features(description)}
        ],
    }


class _NoAliases(yaml.SafeDumper):
    """Write repeated structures out in full: the Hub's YAML reader is not told about anchors."""

    def ignore_aliases(self, data) -> bool:
        return True


def dataset_card(description: dict, refused: dict[str, int] | None = None) -> str:
    """``OUT/README.md``: the YAML header ``datasets`` reads, then what the dataset is.
    ``refused``: clips per split that the flight or visibility check refused (``refused.jsonl``),
    left out of the counts."""
    d = description
    refused = {split: n for split, n in (refused or {}).items() if n}
    made = d["num_clips"] - sum(refused.values())
    header = yaml.dump(_header(d), Dumper=_NoAliases, sort_keys=False, allow_unicode=True)
    generator = d["generator"]
    lines = [
        _CARD_HEADER + header + "---",
        "",
        f"# {d['name']}",
        "",
        "Synthetic videos of the Aqua hexapod AUV performing the gestural messages of RRCommNet",
        f"(Enan et al., IROS 2022), rendered by {generator['name']} {generator['version']} with",
        f"master seed {d['master_seed']}: {made} clips at {d['width']} x {d['height']}"
        f" px and {d['fps']:g} frames/s, H.264 ({d['codec']['encoder']}, {d['codec']['pix_fmt']})"
        " MP4. Test clips come from waters that no training clip shows.",
        "",
        "## Loading",
        "",
        "```python",
        "from datasets import load_dataset",
        "",
        'ds = load_dataset("path/to/this/folder")  # decoding the videos needs torchcodec',
        'ds["train"].features["label"].names     # the classes, in classInd.txt order',
        "```",
        "",
        "`label` is a `ClassLabel` whose ids are the records' `label_id` (0-based), so the",
        "ids are the same in every dataset aqua-sim makes, whatever messages it holds.",
        "`annotations/{train,test}.txt` list `<split>/<path> <label_id>` for other loaders, and",
        "`ground_truth/<clip>.npz` holds each frame's pose, setpoints, camera and robot box",
        "(aqua-sim's docs/dataset.md describes every file and field).",
        "",
        "## Splits",
        "",
        "| split | clips | waters |",
        "|---|---:|---|",
    ]
    for split in fmt.SPLITS:
        info = d["splits"].get(split, {"clips": 0, "conditions": []})
        clips = info["clips"] - refused.get(split, 0)
        lines.append(f"| {split} | {clips} | {', '.join(info['conditions']) or '-'} |")
    if refused:
        lines += [
            "",
            f"{sum(refused.values())} planned clips are not in it: the flight or visibility "
            f"check refused them ({fmt.REFUSED} lists each and why).",
        ]
    lines += [
        "",
        "## Classes",
        "",
        "| label_id | label | type | what the robot does |",
        "|---:|---|---|---|",
    ]
    lines += [
        f"| {c['label_id']} | {c['label']} | {c['type']} | {c['description']} |"
        for c in d["classes"]
    ]
    lines += [
        "",
        "Types: D directive, I/C information or command, CC communication control.",
        "",
    ]
    return "\n".join(lines)


def card_class_names(text: str, source: str = fmt.DATASET_CARD) -> list[str]:
    """The ``label`` ClassLabel names of a card's YAML header, by id; a card that does not
    declare them is refused, naming ``source``."""
    if not text.startswith(_CARD_HEADER):
        raise fmt.DatasetError(f"{source}: no YAML header (the card starts with '---')")
    end = text.find("\n---", len(_CARD_HEADER) - 1)
    if end < 0:
        raise fmt.DatasetError(f"{source}: the YAML header has no closing '---'")
    try:
        header = yaml.safe_load(text[len(_CARD_HEADER) : end])
        configs = header["configs"]
        label = next(f for c in configs for f in c["features"] if f.get("name") == "label")
        names = label["dtype"]["class_label"]["names"]
        return [names[k] for k in sorted(names, key=int)]
    except (yaml.YAMLError, KeyError, TypeError, ValueError, StopIteration) as exc:
        raise fmt.DatasetError(
            f"{source}: configs[].features has no label class_label names ({exc!r})"
        ) from None
