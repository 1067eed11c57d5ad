"""What a training run is: ``TrainOptions`` (what ``aqua-sim train`` takes, stored in every
checkpoint), their checks, and which of them a resumed run must keep."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from aqua_sim.rrcommnet.data.transforms import CROP_SCALES
from aqua_sim.rrcommnet.model import DEFAULT_CPU_VARIANT, get_config

# AdamW peak learning rates. The paper's 1e-4 fine-tunes Kinetics weights; from random weights
# the CPU variant learns several times faster at 1e-3.
FINETUNE_LR = 1e-4
SCRATCH_LR = 1e-3
DEFAULT_EPOCHS = 30

# Options that define the run: a resume must not change them (it would not continue the run).
RUN_DEFINING = (
    "model",
    "batch_size",
    "accum_steps",
    "lr",
    "weight_decay",
    "warmup_frac",
    "seed",
    "val",
    "val_conditions",
    "flip",
    "crop_scales",
    "colour_jitter",
    "bf16",
    "init",
)  # model_overrides are checked through the model config they resolve to (``train``)


@dataclasses.dataclass
class TrainOptions:
    """What ``aqua-sim train`` takes; stored in every checkpoint."""

    data: str
    out: str
    model: str = DEFAULT_CPU_VARIANT
    epochs: int | None = None  # None: DEFAULT_EPOCHS, or with resume the run's own
    # Clips per batch over all processes: with N processes (torchrun) each takes batch_size / N,
    # so a recipe means the same optimizer steps on any number of them.
    batch_size: int = 8
    accum_steps: int = 1  # optimizer step every accum_steps batches (effective batch grows)
    lr: float | None = None  # AdamW peak; None: FINETUNE_LR with --pretrained, else SCRATCH_LR
    weight_decay: float = 0.01
    warmup_frac: float = 0.05  # linear warm-up over this fraction of all steps, then cosine
    seed: int = 0
    val: str = "heldout"  # "heldout" (val_conditions training conditions), "test" or "none"
    val_conditions: int = 2
    flip: bool = True
    crop_scales: tuple[float, ...] = CROP_SCALES  # of the short side, drawn per clip
    colour_jitter: float = 0.0  # per-clip tint strength (rdata.colour_jitter); 0: the paper's
    # CPU: bfloat16 autocast where the CPU has it natively (CUDA: always AMP). Off by default:
    # with torch 2.13's oneDNN it diverged or crashed on an AVX-512 BF16 AMD EPYC (Zen 4).
    bf16: bool = False
    channels_last: bool = True
    device: str = "auto"
    workers: int = 1
    cache_frames: bool = False  # keep decoded clips in memory (needs workers=0)
    threads: int = 0  # torch CPU threads; 0: torch's default (one per core)
    pretrained: str | None = None
    init: str | None = None  # an aqua-sim checkpoint whose weights the run starts from
    resume: bool = False
    stop_after: int | None = None  # end this invocation after that epoch (resume later)
    progress: bool = True
    model_overrides: dict = dataclasses.field(default_factory=dict)  # RRCommNetConfig fields
    recipe: str | None = None  # the --config file the options were read from, for the record

    def __post_init__(self) -> None:
        if self.lr is None:
            self.lr = FINETUNE_LR if self.pretrained or self.init else SCRATCH_LR

    def validate(self) -> None:
        checks = [
            (
                self.epochs is None or self.epochs >= 1,
                f"--epochs must be at least 1, got {self.epochs}",
            ),
            (self.batch_size >= 1, f"--batch must be at least 1, got {self.batch_size}"),
            (self.accum_steps >= 1, f"--accum must be at least 1, got {self.accum_steps}"),
            (self.lr > 0, f"--lr must be positive, got {self.lr}"),
            (self.workers >= 0, f"--workers must be non-negative, got {self.workers}"),
            (not (self.cache_frames and self.workers), "--cache-frames needs --workers 0"),
            (not (self.pretrained and self.init), "--pretrained and --init exclude each other"),
            (
                self.val in ("heldout", "test", "none"),
                f"--val must be heldout, test or none, got {self.val!r}",
            ),
            (
                len(self.crop_scales) > 0 and all(0.3 <= c <= 1.0 for c in self.crop_scales),
                f"--crop-scales must lie in [0.3, 1], got {self.crop_scales}",
            ),
            (
                0.0 <= self.colour_jitter < 1.0,
                f"--colour-jitter must lie in [0, 1), got {self.colour_jitter}",
            ),
            (
                0.0 <= self.warmup_frac < 1.0,
                f"warmup_frac must lie in [0, 1), got {self.warmup_frac}",
            ),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)


# Command-line flags of the run-defining options whose flag is not --<name with dashes>.
_FLAGS = {
    "batch_size": "--batch",
    "accum_steps": "--accum",
    "flip": "--no-flip",
    "bf16": "--bf16",
    "warmup_frac": "no flag: TrainOptions.warmup_frac",
}

# Model config fields that `aqua-sim train` options set, and those options (train_cli.py reads them
# into model_overrides; a refused resume names them).
CONFIG_FLAGS = {
    "num_frames": "--frames",
    "crop_px": "--crop-px",
    "input_norm": "--input-norm",
    "temporal_sampling": "--temporal-sampling",
    "keep_time_stages": "--keep-time-stages",
}


def flag_of(name: str) -> str:
    """The command-line flag of a ``TrainOptions`` field, for messages."""
    return _FLAGS.get(name, "--" + name.replace("_", "-"))


def check_resume(options: TrainOptions, stored: dict, *, epochs_done: int, path) -> None:
    """Refuse to resume the run whose saved options are ``stored`` (today's names, from
    ``checkpoint.saved_options``) with options that would not continue it."""
    defaults = {f.name: f.default for f in dataclasses.fields(TrainOptions)}
    for name in RUN_DEFINING:  # an option newer than the checkpoint had its default then
        then = stored.get(name, defaults[name])
        if then != getattr(options, name):
            raise ValueError(
                f"cannot resume {path}: {name}={getattr(options, name)!r} ({flag_of(name)}) "
                f"differs from the run's {then!r}; resume with the run's options or start a new "
                f"--out"
            )
    if options.epochs < epochs_done:
        raise ValueError(
            f"cannot resume {path}: it has {epochs_done} epochs, --epochs is {options.epochs}"
        )


def check_model_flags(options: TrainOptions) -> None:
    """Refuse bad --frames / --crop-px / ... before anything is read, naming the flag."""
    try:
        get_config(options.model, num_classes=2, **options.model_overrides)
    except ValueError as exc:
        message = str(exc)
        for name, flag in CONFIG_FLAGS.items():
            if message.startswith(name):
                message = flag + message[len(name) :]
        raise ValueError(message) from None


def check_run_folder(options: TrainOptions) -> None:
    """Refuse to overwrite a run, or to resume one that is not there. Every rank checks before
    it joins the others, so none can see a file rank 0 has just written."""
    last_path = Path(options.out) / "last.pt"
    if last_path.exists() and not options.resume:
        raise FileExistsError(
            f"{last_path} exists: pass --resume to continue it, or choose a new --out"
        )
    if options.resume and not last_path.exists():
        raise FileNotFoundError(f"--resume: no checkpoint {last_path} to resume from")
