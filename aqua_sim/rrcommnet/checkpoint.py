"""The trainer's checkpoints: writing them whole, reading them safely, turning them back into
a network, and which config fields a run may change from its checkpoint's (``--init``,
``--resume``).

A checkpoint is a dict saved with ``torch.save`` and read with ``weights_only=True``:
``format``, ``config`` (the ``RRCommNetConfig``), ``class_names``, ``options`` (the
``TrainOptions`` of the run), ``epoch``, ``best_val_accuracy`` and ``model`` (the state dict of
the bare network, never a ``DistributedDataParallel`` wrapper's); ``last.pt`` adds the
optimizer, scheduler, gradient scaler and metrics history for ``--resume``. A *compact*
checkpoint (``aqua-sim export --compact``) keeps only what inference needs, its weights in float16;
the bundled model (``BUNDLED_CHECKPOINT``) is one.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import torch

from aqua_sim import MODELS_DIR
from aqua_sim.io import atomic_open
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet.model import (
    RRCommNet,
    RRCommNetConfig,
    build_rrcommnet,
    torch_load_problem,
)
from aqua_sim.rrcommnet.options import CONFIG_FLAGS

CHECKPOINT_FORMAT = "aqua-sim-rrcommnet/1"

#: The recognizer that ships with the clone (models/rrcommnet-cpu/README.md is its card):
#: what ``predict`` (also ``--stream``), ``evaluate`` and ``export`` use without --checkpoint.
BUNDLED_CHECKPOINT = MODELS_DIR / "rrcommnet-cpu" / "rrcommnet-cpu.pt"

# What a compact checkpoint keeps of a run's checkpoint (the rest is for --resume).
COMPACT_KEYS = ("format", "config", "class_names", "options", "epoch", "best_val_accuracy")

# Option names that runs saved under another spelling; a checkpoint's options are read with
# these renamed, so older runs resume and compare like new ones.
LEGACY_OPTION_NAMES = {"color_jitter": "colour_jitter"}


def atomic_torch_save(obj, path: Path) -> None:
    """``torch.save`` through an atomic open: a torn write keeps the old file."""
    with atomic_open(path, "wb") as f:
        torch.save(obj, f)


def bare_state_dict(state: dict) -> dict:
    """A model state dict without the ``module.`` prefix that a (Distributed)DataParallel
    wrapper puts on every key, so it loads into the bare network."""
    if state and all(k.startswith("module.") for k in state):
        return {k.removeprefix("module."): v for k, v in state.items()}
    return state


def saved_options(ckpt: dict) -> dict:
    """The checkpoint's training options under today's names (``LEGACY_OPTION_NAMES``)."""
    options = dict(ckpt.get("options") or {})
    for old, new in LEGACY_OPTION_NAMES.items():
        if old in options:
            options.setdefault(new, options.pop(old))
    return options


def load_checkpoint(path: str | Path) -> dict:
    """A checkpoint of this trainer (``last.pt`` or ``best.pt``), loaded with weights_only;
    its ``options`` carry today's names and its ``model`` no wrapper prefix."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ValueError(f"cannot read checkpoint {path}: {torch_load_problem(exc)}") from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path} is not an aqua-sim RRCommNet checkpoint")
    if "options" in ckpt:
        ckpt["options"] = saved_options(ckpt)
    if isinstance(ckpt.get("model"), dict):
        ckpt["model"] = bare_state_dict(ckpt["model"])
    return ckpt


def checkpoint_or_bundled(path: str | Path | None) -> Path:
    """``path``, or the bundled model where none is given (refused, saying why, if missing)."""
    if path:
        return Path(path)
    if not BUNDLED_CHECKPOINT.is_file():
        raise FileNotFoundError(
            f"no --checkpoint given and the bundled model {BUNDLED_CHECKPOINT} is missing "
            f"(it ships with the git clone; {MODELS_DIR.name}/ is read from the clone aqua_sim "
            "was installed from with pip install -e, or from $AQUA_SIM_ROOT)"
        )
    return BUNDLED_CHECKPOINT


def compact_checkpoint(ckpt: dict, *, source: str, dtype=torch.float16) -> dict:
    """What inference needs of ``ckpt`` (``COMPACT_KEYS`` and the weights, floating-point ones
    cast to ``dtype``), with ``source`` (the checkpoint it came from) kept as provenance; it
    loads wherever a run's checkpoint does, into a float32 network."""
    compact = {key: ckpt[key] for key in COMPACT_KEYS if key in ckpt}
    compact["model"] = {
        name: value.to(dtype) if value.is_floating_point() else value
        for name, value in bare_state_dict(ckpt["model"]).items()
    }
    compact["compacted_from"] = {"checkpoint": source, "dtype": str(dtype).removeprefix("torch.")}
    return compact


def non_finite_tensors(state: dict) -> list[str]:
    """Names of the floating-point tensors of a state dict that hold NaN or infinite values."""
    return [
        name
        for name, value in state.items()
        if torch.is_tensor(value) and value.is_floating_point() and not value.isfinite().all()
    ]


def model_from_checkpoint(
    ckpt: dict, path: str | Path = "checkpoint"
) -> tuple[RRCommNet, list[str]]:
    """The trained network (eval mode, CPU) and its class names; refuses NaN weights."""
    state = bare_state_dict(ckpt["model"])
    broken = non_finite_tensors(state)
    if broken:
        raise ValueError(
            f"{path}: {len(broken)} weight tensors hold NaN or infinite values (first "
            f"{broken[0]}): the run that wrote it diverged"
        )
    config = RRCommNetConfig.from_dict(ckpt["config"])
    model = build_rrcommnet(config=config)
    model.load_state_dict(state)  # copies, casting a compact checkpoint's float16 to float32
    return model.eval(), list(ckpt["class_names"])


def check_classes(ckpt_classes, dataset: rdata.GestureDataset, ckpt_path) -> None:
    """Refuse a dataset whose classes (names or order) differ from the checkpoint's."""
    if list(ckpt_classes) != list(dataset.classes):
        raise rdata.DatasetError(
            f"classes of {dataset.root / 'classInd.txt'} {list(dataset.classes)} differ from those "
            f"the checkpoint {ckpt_path} was trained on {list(ckpt_classes)}"
        )


# Config fields that shape no tensor of the network: a run may start from a checkpoint's weights
# with other values of these (e.g. trained at 64 px, continued at 112 px).
INPUT_ONLY_FIELDS = (
    "crop_px",
    "input_norm",
    "temporal_sampling",
    "frame_step",
    "dropout",
    "mask_prob",
    "mask_keep_one",
)


def config_differences(
    ours: RRCommNetConfig, theirs: RRCommNetConfig, *, label: str, ignore=()
) -> list[str]:
    """The fields where two model configs differ, as ``name=ours (label: theirs)``."""
    return [
        f"{f.name}={getattr(ours, f.name)!r} ({label}: {getattr(theirs, f.name)!r})"
        for f in dataclasses.fields(RRCommNetConfig)
        if f.name not in ignore and getattr(ours, f.name) != getattr(theirs, f.name)
    ]


def init_from_checkpoint(model: RRCommNet, path: str | Path, dataset: rdata.GestureDataset) -> dict:
    """Load an earlier run's weights into ``model``, which must be the same network (its
    input may differ, ``INPUT_ONLY_FIELDS``); returns the checkpoint."""
    ckpt = load_checkpoint(path)
    check_classes(ckpt["class_names"], dataset, path)
    then = RRCommNetConfig.from_dict(ckpt["config"])
    differ = config_differences(model.config, then, label="checkpoint", ignore=INPUT_ONLY_FIELDS)
    if differ:
        raise ValueError(
            f"--init {path}: its network differs from this run's in {', '.join(differ)}; only "
            f"{', '.join(INPUT_ONLY_FIELDS)} may change (pass the checkpoint's --model, --frames)"
        )
    model.load_state_dict(ckpt["model"])
    return ckpt


# Config fields a resumed run keeps from its checkpoint whatever the variant now says: they
# shape no tensor and no option sets them, so a run begun before they existed goes on as it began.
KEPT_ON_RESUME = ("mask_keep_one",)


def resumed_config(
    config: RRCommNetConfig, ckpt: dict, path: Path, *, model_name: str
) -> RRCommNetConfig:
    """``config`` with the run's ``KEPT_ON_RESUME`` values; refused if anything else differs."""
    stored = RRCommNetConfig.from_dict(ckpt["config"])
    kept = {name: getattr(stored, name) for name in KEPT_ON_RESUME}
    for name, value in kept.items():
        if value != getattr(config, name):
            print(f"resuming with the run's {name}={value!r}", file=sys.stderr)
    config = dataclasses.replace(config, **kept)
    if stored != config:
        fields = config_differences(config, stored, label="run")
        flags = [
            f"{flag} {getattr(stored, name)}"
            for name, flag in CONFIG_FLAGS.items()
            if getattr(stored, name) != getattr(config, name)
        ]
        fix = f"pass the run's {' '.join(flags)}" if flags else "resume with the run's --model"
        raise ValueError(
            f"cannot resume {path}: --model {model_name} differs from the run's "
            f"model config in {', '.join(fields)} (the options differ, or a variant's default "
            f"has changed since the run began): {fix}"
        )
    return config
