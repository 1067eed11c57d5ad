"""The dataset's plan: which clips, their stable ids, their seeds, and the resolved config.

Every (message, condition, instance) is one clip with a stable id (``BATTERY_LOW__pool_tiles__00``)
and a seed derived from the master seed and that identity through ``np.random.SeedSequence``: a
BLAKE2b hash of the identity is the spawn key (never Python's salted ``hash()``), so a clip's
seed does not depend on which other clips are made, in what order, or by which worker. One
scene seed per condition places that condition's objects identically for all its clips.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from aqua_sim import __version__
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset import video
from aqua_sim.dataset.format import FORMAT_VERSION, LAYERS, DatasetError

DEFAULT_SIZE = (320, 256)  # width, height: the paper's input
DEFAULT_FPS = 30.0
#: Share of a clip's frames in which the robot must be visible (``--min-visibility``).
DEFAULT_MIN_VISIBILITY = 0.95
MAX_SIDE_PX = 4096
MAX_INSTANCES = 1000
MAX_RANDOM_CONDITIONS = 1000
#: Where a clip's robot colour comes from: its condition's ``robot.colour`` (one per water), or
#: drawn per clip from the robot colours (so every water shows many colours).
ROBOT_COLOUR_MODES = ("condition", "per-clip")


def clip_id(label: str, condition_id: str, instance: int) -> str:
    return f"{label}__{condition_id}__{instance:02d}"


def _spawn_key(*parts: str) -> tuple[int, ...]:
    """Four 32-bit words of a BLAKE2b hash: stable across runs and machines, unlike ``hash()``."""
    digest = hashlib.blake2b("\x1f".join(parts).encode(), digest_size=16).digest()
    return tuple(int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4))


def derive_seed(master_seed: int, *identity: str) -> int:
    """A 53-bit seed for ``identity`` under ``master_seed`` (exact in any JSON reader)."""
    sequence = np.random.SeedSequence(master_seed, spawn_key=_spawn_key(*identity))
    return int(sequence.generate_state(1, np.uint64)[0] >> np.uint64(11))


def clip_seed(master_seed: int, gesture_id: str, condition_id: str, instance: int) -> int:
    return derive_seed(master_seed, "clip", gesture_id, condition_id, str(instance))


def scene_seed(master_seed: int, condition_id: str) -> int:
    return derive_seed(master_seed, "scene", condition_id)


def drawn_robot_colour(master_seed: int, gesture_id: str, condition_id: str, instance: int) -> str:
    """A robot colour name for one clip, from a seed of its own (the clip's seed, and so its
    motion and rendering noise, is the same as without it)."""
    from aqua_sim.conditions import ROBOT_COLOURS

    names = tuple(ROBOT_COLOURS)
    seed = derive_seed(master_seed, "robot-colour", gesture_id, condition_id, str(instance))
    return names[int(np.random.default_rng(seed).integers(len(names)))]


def clip_generators(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The clip's two independent streams: simulation (gesture variation) and rendering."""
    sim, render = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(sim), np.random.default_rng(render)


# -- the plan -----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ClipJob:
    """One clip to make, with everything that names and seeds it."""

    clip_id: str
    gesture_id: str
    condition_id: str
    instance: int
    split: str
    label: str
    label_id: int  # 0-based class index
    class_dir: str  # NN_CLASS
    seed: int
    scene_seed: int
    robot_colour: str | None = None  # drawn for this clip; None: the condition's

    @property
    def file_name(self) -> str:
        """The video's path relative to its split folder (``metadata.jsonl``'s ``file_name``)."""
        return f"{self.class_dir}/{self.clip_id}.mp4"


def plan_jobs(
    gestures: Sequence,
    conditions: Sequence,
    *,
    instances: int,
    seed: int,
    num_classes: int,
    robot_colour: str = "condition",
) -> list[ClipJob]:
    """Every (message, condition, instance) in class, condition, instance order."""
    robot_colour = check_robot_colour(robot_colour)
    jobs = []
    for gesture in gestures:
        folder = fmt.class_folder(gesture.index, gesture.label, num_classes)
        for condition in conditions:
            if condition.split not in fmt.SPLITS:
                raise DatasetError(
                    f"condition {condition.id}: split {condition.split!r} "
                    f"is not one of {', '.join(fmt.SPLITS)}"
                )
            for k in range(instances):
                jobs.append(
                    ClipJob(
                        clip_id=clip_id(gesture.label, condition.id, k),
                        gesture_id=gesture.id,
                        condition_id=condition.id,
                        instance=k,
                        split=condition.split,
                        label=gesture.label,
                        label_id=gesture.index - 1,
                        class_dir=folder,
                        seed=clip_seed(seed, gesture.id, condition.id, k),
                        scene_seed=scene_seed(seed, condition.id),
                        robot_colour=(
                            drawn_robot_colour(seed, gesture.id, condition.id, k)
                            if robot_colour == "per-clip"
                            else None
                        ),
                    )
                )
    ids = [j.clip_id for j in jobs]
    if len(set(ids)) != len(ids):
        raise DatasetError("two clips share an id: message labels or condition ids repeat")
    return jobs


def jsonable(value):
    """``value`` with numpy scalars and arrays turned into plain JSON types."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def check_size(size) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        raise DatasetError(f"size {size!r}: expected (width, height)") from None
    for name, v in (("width", width), ("height", height)):
        if not 16 <= v <= MAX_SIDE_PX or v % 2:
            raise DatasetError(
                f"size {width}x{height}: {name} must be an even number of pixels "
                f"from 16 to {MAX_SIDE_PX} (H.264 yuv420p needs even sides)"
            )
    return width, height


def check_layers(layers) -> tuple[str, ...]:
    layers = tuple(layers or ())
    unknown = [name for name in layers if name not in LAYERS]
    if unknown:
        raise DatasetError(f"unknown layer(s) {', '.join(unknown)}; valid: {', '.join(LAYERS)}")
    return tuple(name for name in LAYERS if name in layers)


def check_robot_colour(mode: str) -> str:
    if mode not in ROBOT_COLOUR_MODES:
        raise DatasetError(
            f"robot colour {mode!r}: valid choices are {', '.join(ROBOT_COLOUR_MODES)}"
        )
    return mode


def check_int(name: str, value, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise DatasetError(f"{name} must be an integer, got {value!r}")
    if not minimum <= value <= maximum:
        raise DatasetError(f"{name}={value} must be from {minimum} to {maximum}")
    return int(value)


def resolve_inputs(
    gestures, conditions, random_conditions: int, seed: int, allow_infeasible: bool = False
):
    """All messages (class list), and the messages and conditions selected for this run."""
    from aqua_sim.conditions import load_conditions, resolve_conditions, sample_conditions
    from aqua_sim.sim.gestures import load_gestures, resolve_gestures

    all_gestures = load_gestures(allow_infeasible=allow_infeasible)
    try:
        selected = resolve_gestures(gestures, all_gestures)
        chosen = resolve_conditions(conditions, load_conditions())
    except ValueError as exc:
        raise DatasetError(str(exc)) from None
    if random_conditions:
        rng = np.random.default_rng(np.random.SeedSequence(derive_seed(seed, "random-conditions")))
        sampled = sample_conditions(random_conditions, rng)
        sampled = list(sampled.values()) if isinstance(sampled, dict) else list(sampled)
        clash = {c.id for c in sampled} & {c.id for c in chosen}
        if clash:
            raise DatasetError(f"sampled condition ids clash with named ones: {sorted(clash)}")
        chosen += sampled
    return all_gestures, selected, chosen


def gesture_digest(gesture) -> str:
    """A short hash of a gesture's fields: a resumed run with an edited gesture file is refused."""
    fields = {k: v for k, v in dataclasses.asdict(gesture).items() if k != "path"}
    text = json.dumps(jsonable(fields), sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def condition_config(condition) -> dict:
    """A condition's resolved config, without the machine's path to its file."""
    out = jsonable(condition.to_dict())
    if isinstance(out.get("source"), str) and out["source"] != "sampled":
        out["source"] = Path(out["source"]).name
    return out


def _package_version(name: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


def generator_versions() -> dict[str, str]:
    """The versions of what decides a clip's bytes, in this process (recorded in the config)."""
    return {
        "aqua_sim": __version__,
        "mujoco": _package_version("mujoco"),
        "av": _package_version("av"),
        "numpy": _package_version("numpy"),
    }


def resolved_config(
    gestures,
    conditions,
    *,
    seed,
    instances,
    random_conditions,
    size,
    fps,
    layers,
    max_duration_s,
    robot_colour="condition",
    allow_infeasible=False,
    min_visibility=DEFAULT_MIN_VISIBILITY,
) -> dict:
    """Everything that decides the dataset's bytes; a resumed run must match it exactly."""
    config = {
        "format_version": FORMAT_VERSION,
        "generator": generator_versions(),
        "seed": seed,
        "messages": {g.id: gesture_digest(g) for g in gestures},
        "conditions": {c.id: condition_config(c) for c in conditions},
        "random_conditions": random_conditions,
        "instances": instances,
        "width": size[0],
        "height": size[1],
        "fps": fps,
        "layers": list(layers),
        "max_duration_s": max_duration_s,
        # Always written: it sets the camera distance, and a dataset made before the rule
        # existed (camera never closed in) must not be resumed under it.
        "min_visibility": min_visibility,
        "video": {
            "encoder": video.CODEC,
            "pix_fmt": video.PIX_FMT,
            "preset": video.PRESET,
            "crf": video.CRF,
        },
    }
    # Only when not the default, so datasets made before the setting existed still resume.
    if robot_colour != "condition":
        config["robot_colour"] = robot_colour
    if allow_infeasible:  # clips whose gesture missed a target are labelled too
        config["allow_infeasible"] = True
    return config


def dataset_description(all_gestures, jobs: list[ClipJob], conditions, config: dict) -> dict:
    splits = {}
    for split in fmt.SPLITS:
        ids = [c.id for c in conditions if c.split == split]
        splits[split] = {"conditions": ids, "clips": sum(j.split == split for j in jobs)}
    return {
        "name": "aqua-sim RRCommNet gestures",
        "format_version": FORMAT_VERSION,
        "classes": [
            {
                "index": g.index,
                "label_id": g.index - 1,
                "label": g.label,
                "id": g.id,
                "name": g.name,
                "type": g.type,
                "description": g.description,
            }
            for g in all_gestures.values()
        ],
        "num_classes": len(all_gestures),
        "fps": config["fps"],
        "width": config["width"],
        "height": config["height"],
        "codec": {
            "container": "mp4",
            "codec": "h264",
            "encoder": video.CODEC,
            "pix_fmt": video.PIX_FMT,
            "preset": video.PRESET,
            "crf": video.CRF,
        },
        "generator": {"name": "aqua-sim", "version": __version__},
        "master_seed": config["seed"],
        "num_clips": len(jobs),
        "splits": splits,
        "layers": config["layers"],
        "config": config,
    }
