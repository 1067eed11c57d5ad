"""RRCommNet: a 3D ResNeXt backbone and a one-block BERT head over its temporal features.

The architecture follows Enan et al. (IROS 2022), which builds on Kalfaoglu et al.'s late
temporal modelling: a 3D ResNeXt-101 in the style of Hara et al. (3D-ResNets-PyTorch) without
its average pool and classifier, whose last bottleneck is replaced by one that outputs
``d_model`` = 512 channels; spatial average pooling gives one feature per remaining time step;
a BERT block (learnable classification token and positional embedding) attends over them and
a linear layer reads the message scores off the classification token.

Clips enter as ``[batch, frames, 3, height, width]`` (the layout the data pipeline produces) and
are normalised pixels (see ``data.normalize_input``). Module names match the 3D-ResNets-PyTorch
checkpoint layout (``conv1``, ``bn1``, ``layer1.0.conv2`` ...) so that Kinetics weights load by
name (``load_pretrained_backbone``). No I/O here besides that loader.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

# How a clip becomes network input (data.normalize_input): "dataset" subtracts one fixed mean
# pixel (the paper's recipe, what Kinetics weights expect); "clip" standardises each input per
# colour channel over its own frames and pixels.
INPUT_NORMS = ("dataset", "clip")
# Which frames of a clip make one input (data.training_indices, data.test_chunks): "window" is
# the paper's (num_frames, every frame_step-th, from one window; at test every consecutive
# window of the clip); "whole" spreads num_frames over the whole clip (one frame per equal
# segment, a random one in training, the middle one at test), so one input sees all of a
# gesture however long it is, and the frame spacing tells its duration.
TEMPORAL_SAMPLINGS = ("window", "whole")


@dataclasses.dataclass(frozen=True)
class RRCommNetConfig:
    """Everything that fixes the network's shape; stored in every checkpoint."""

    num_classes: int = 15
    # Backbone (3D ResNeXt, Hara et al.): blocks per stage, grouped-conv widths, outputs.
    blocks_per_stage: tuple[int, ...] = (3, 4, 23, 3)
    stem_channels: int = 64
    inner_widths: tuple[int, ...] = (128, 256, 512, 1024)
    out_widths: tuple[int, ...] = (256, 512, 1024, 2048)
    cardinality: int = 32
    # How many of the last time-halving layers (the stem max-pool, then the first block of
    # every stage but the first) keep every time step: temporal stride 1 there, so the BERT
    # head attends over more feature steps (rrcommnet-cpu at 16 frames: 1, 2, 4 for 0, 1, 2).
    # 0 is Hara's ResNeXt; the weights' shapes do not depend on it.
    keep_time_stages: int = 0
    # The last bottleneck is replaced by one that maps to d_model channels (authors' code).
    head_block_inner_width: int = 256
    # BERT head.
    d_model: int = 512
    num_heads: int = 4
    ffn_width: int = 2048
    dropout: float = 0.1
    mask_prob: float = 0.1
    # A training input whose feature steps are all drawn masked keeps the one with the largest
    # draw visible: with few steps (one for rrcommnet-cpu at 16 frames) masking would otherwise
    # leave the classification token nothing to read, a mask_prob share of every batch wasted.
    mask_keep_one: bool = True
    # Input: num_frames frames taken every frame_step-th frame of the source, square crops.
    num_frames: int = 64
    frame_step: int = 1
    crop_px: int = 112
    input_norm: str = "dataset"  # one of INPUT_NORMS
    temporal_sampling: str = "window"  # one of TEMPORAL_SAMPLINGS; frame_step is for "window"

    def __post_init__(self):
        stages = len(self.blocks_per_stage)
        if not (stages == len(self.inner_widths) == len(self.out_widths)) or stages == 0:
            raise ValueError(
                "blocks_per_stage, inner_widths and out_widths need one entry per stage"
            )
        if any(n < 1 for n in self.blocks_per_stage):
            raise ValueError(f"every stage needs at least one block: {self.blocks_per_stage}")
        if not 0 <= self.keep_time_stages <= stages:
            raise ValueError(
                f"keep_time_stages must lie in 0..{stages} (the time-halving layers of "
                f"{stages} stages), got {self.keep_time_stages}"
            )
        for width in (*self.inner_widths, self.head_block_inner_width):
            if width % self.cardinality:
                raise ValueError(
                    f"inner width {width} is not a multiple of cardinality {self.cardinality}"
                )
        if self.d_model % self.num_heads:
            raise ValueError(
                f"d_model {self.d_model} is not divisible by num_heads {self.num_heads}"
            )
        if self.num_classes < 2:
            raise ValueError(f"num_classes must be at least 2, got {self.num_classes}")
        if not 0.0 <= self.mask_prob < 1.0 or not 0.0 <= self.dropout < 1.0:
            raise ValueError("mask_prob and dropout must lie in [0, 1)")
        for name, least in (("num_frames", 1), ("frame_step", 1), ("crop_px", 16)):
            if getattr(self, name) < least:
                raise ValueError(f"{name} must be at least {least}, got {getattr(self, name)}")
        if self.input_norm not in INPUT_NORMS:
            raise ValueError(f"unknown input_norm {self.input_norm!r}; choose one of {INPUT_NORMS}")
        if self.temporal_sampling not in TEMPORAL_SAMPLINGS:
            raise ValueError(
                f"unknown temporal_sampling {self.temporal_sampling!r}; "
                f"choose one of {TEMPORAL_SAMPLINGS}"
            )

    @property
    def window_frames(self) -> int:
        """Source frames one input spans (64 for both RRCommNet and RRCommNet-Skip)."""
        return self.num_frames * self.frame_step

    @property
    def time_strides(self) -> tuple[int, ...]:
        """Temporal stride of the stem max-pool, then of the first block of stages 2, 3, ..."""
        halving = len(self.blocks_per_stage) - self.keep_time_stages
        return tuple(2 if layer < halving else 1 for layer in range(len(self.blocks_per_stage)))

    @property
    def feature_steps(self) -> int:
        """Time steps left after the backbone: each stride-2 layer halves time (ceil)."""
        steps = self.num_frames
        for stride in self.time_strides:
            steps = (steps + stride - 1) // stride
        return steps

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> RRCommNetConfig:
        """The config stored in a checkpoint; fields it predates take what such runs did."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown RRCommNet config fields: {unknown}")
        fixed = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
        return cls(**{**LEGACY_CONFIG_VALUES, **fixed})


# What runs did before a config field existed, where that differs from the field's default:
# checkpoints written then lack the field, and from_dict gives them this value.
LEGACY_CONFIG_VALUES = {"mask_keep_one": False}


# Named variants. The CPU variant keeps the ResNeXt design (stem, four stages, cardinality 32,
# the BERT head) at a size that trains on a 2-core CPU in about an hour on 300 clips; the
# measurements behind the choice are in docs/training.md and BENCHMARKS.md.
VARIANTS: dict[str, RRCommNetConfig] = {
    "rrcommnet": RRCommNetConfig(),
    "rrcommnet-skip": RRCommNetConfig(num_frames=32, frame_step=2),
    "rrcommnet-cpu": RRCommNetConfig(
        blocks_per_stage=(2, 2, 2, 2),
        stem_channels=32,
        inner_widths=(64, 128, 256, 512),
        out_widths=(128, 256, 512, 1024),
        head_block_inner_width=128,
        d_model=256,
        num_heads=4,
        ffn_width=1024,
        num_frames=32,
        frame_step=2,
        crop_px=64,
        # Trained from scratch, per-clip standardisation learns faster and transfers better to
        # unseen water than the paper's fixed mean (28.0 % against 18.7 % held-out accuracy
        # when the two were compared early on, at equal steps).
        input_norm="clip",
        # 32 frames over the whole clip, not a 64-frame window of it: several messages share
        # pieces that a window cannot tell apart.
        temporal_sampling="whole",
    ),
    # For smoke runs and tests (seconds per epoch on a handful of clips): three stages, so the
    # last batch norms still see 3 x 3 positions per clip at 48 px.
    "rrcommnet-tiny": RRCommNetConfig(
        blocks_per_stage=(1, 1, 1),
        stem_channels=8,
        inner_widths=(32, 32, 64),
        out_widths=(16, 32, 64),
        head_block_inner_width=32,
        d_model=32,
        num_heads=4,
        ffn_width=64,
        num_frames=8,
        frame_step=2,
        crop_px=48,
    ),
}
DEFAULT_CPU_VARIANT = "rrcommnet-cpu"


def get_config(name: str, *, num_classes: int, **overrides) -> RRCommNetConfig:
    """The named variant's config for ``num_classes`` messages, with field overrides."""
    if name not in VARIANTS:
        raise ValueError(f"unknown model {name!r}; choose one of {sorted(VARIANTS)}")
    return dataclasses.replace(VARIANTS[name], num_classes=num_classes, **overrides)


class Bottleneck(nn.Module):
    """ResNeXt bottleneck: 1x1x1 reduce, grouped 3x3x3 (strided), 1x1x1 expand, + shortcut."""

    def __init__(
        self,
        *,
        in_ch: int,
        inner_ch: int,
        out_ch: int,
        cardinality: int,
        stride: int | tuple[int, int, int],
    ):
        super().__init__()
        self.conv1 = nn.Conv3d(in_ch, inner_ch, 1, bias=False)
        self.bn1 = nn.BatchNorm3d(inner_ch)
        self.conv2 = nn.Conv3d(
            inner_ch, inner_ch, 3, stride=stride, padding=1, groups=cardinality, bias=False
        )
        self.bn2 = nn.BatchNorm3d(inner_ch)
        self.conv3 = nn.Conv3d(inner_ch, out_ch, 1, bias=False)
        self.bn3 = nn.BatchNorm3d(out_ch)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = None
        if stride not in (1, (1, 1, 1)) or in_ch != out_ch:  # projection shortcut (Hara's B)
            self.downsample = nn.Sequential(
                nn.Conv3d(in_ch, out_ch, 1, stride=stride, bias=False), nn.BatchNorm3d(out_ch)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        shortcut = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        out = self.bn3(self.conv3(out))
        return self.relu(out + shortcut)


def _cpu_autocast_enabled() -> bool:
    try:
        return torch.is_autocast_enabled("cpu")
    except TypeError:  # torch < 2.4 takes no device type
        return torch.is_autocast_cpu_enabled()


class ResNeXt3DBackbone(nn.Module):
    """3D ResNeXt trunk from ``[B, 3, T, H, W]`` to ``[B, d_model, T', H', W']``."""

    def __init__(self, config: RRCommNetConfig):
        super().__init__()
        c = config
        self.conv1 = nn.Conv3d(3, c.stem_channels, 7, stride=(1, 2, 2), padding=3, bias=False)
        self.bn1 = nn.BatchNorm3d(c.stem_channels)
        self.relu = nn.ReLU(inplace=True)
        time_strides = c.time_strides
        self.maxpool = nn.MaxPool3d(3, stride=(time_strides[0], 2, 2), padding=1)
        in_ch = c.stem_channels
        last_stage = len(c.blocks_per_stage) - 1
        for stage, num_blocks in enumerate(c.blocks_per_stage):
            blocks = []
            for index in range(num_blocks):
                is_head_block = stage == last_stage and index == num_blocks - 1
                inner, out = c.inner_widths[stage], c.out_widths[stage]
                if is_head_block:
                    inner, out = c.head_block_inner_width, c.d_model
                stride = (time_strides[stage], 2, 2) if stage > 0 and index == 0 else 1
                blocks.append(
                    Bottleneck(
                        in_ch=in_ch,
                        inner_ch=inner,
                        out_ch=out,
                        cardinality=c.cardinality,
                        stride=stride,
                    )
                )
                in_ch = out
            self.add_module(f"layer{stage + 1}", nn.Sequential(*blocks))
        self.num_stages = len(c.blocks_per_stage)
        self.head_block_name = f"layer{last_stage + 1}.{c.blocks_per_stage[-1] - 1}"
        for m in self.modules():
            if isinstance(m, nn.Conv3d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(m, nn.BatchNorm3d):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)

    def stem_conv(self, x: torch.Tensor) -> torch.Tensor:
        """conv1, in float32 where a CPU bfloat16 autocast would also take its gradient.

        oneDNN 3.12 (torch 2.13's) corrupts the heap in the bfloat16 weight gradient of this
        3-channel 7x7x7 convolution for some shapes (seen at 4 frames on an AVX-512 BF16 AMD
        EPYC): the process then aborts or hangs. So the stem runs in float32 whenever a
        gradient may follow (its cost is measured by benchmarks/bench_stem.py).
        """
        if x.device.type == "cpu" and torch.is_grad_enabled() and _cpu_autocast_enabled():
            with torch.autocast("cpu", enabled=False):
                return self.conv1(x.float())
        return self.conv1(x)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.relu(self.bn1(self.stem_conv(x))))
        for stage in range(1, self.num_stages + 1):
            x = getattr(self, f"layer{stage}")(x)
        return x


class SelfAttention(nn.Module):
    """Multi-head self-attention whose keys can be masked out per position."""

    def __init__(self, *, d_model: int, num_heads: int, dropout: float):
        super().__init__()
        self.num_heads = num_heads
        self.qkv = nn.Linear(d_model, 3 * d_model)
        self.proj = nn.Linear(d_model, d_model)
        self.dropout = dropout

    def forward(self, x: torch.Tensor, key_keep: torch.Tensor | None) -> torch.Tensor:
        batch, length, width = x.shape
        q, k, v = self.qkv(x).view(batch, length, 3, self.num_heads, -1).permute(2, 0, 3, 1, 4)
        mask = (
            None if key_keep is None else key_keep[:, None, None, :]
        )  # [B, 1, 1, L], True = attend
        p = self.dropout if self.training else 0.0
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=mask, dropout_p=p)
        return self.proj(out.transpose(1, 2).reshape(batch, length, width))


class TransformerBlock(nn.Module):
    """Pre-norm transformer block: attention then a two-layer ReLU FFN, each residual."""

    def __init__(self, *, d_model: int, num_heads: int, ffn_width: int, dropout: float):
        super().__init__()
        self.norm1 = nn.LayerNorm(d_model)
        self.attn = SelfAttention(d_model=d_model, num_heads=num_heads, dropout=dropout)
        self.norm2 = nn.LayerNorm(d_model)
        self.ffn = nn.Sequential(
            nn.Linear(d_model, ffn_width),
            nn.ReLU(),
            nn.Dropout(dropout),
            nn.Linear(ffn_width, d_model),
        )
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, key_keep: torch.Tensor | None) -> torch.Tensor:
        x = x + self.drop(self.attn(self.norm1(x), key_keep))
        return x + self.drop(self.ffn(self.norm2(x)))


class BertHead(nn.Module):
    """Classification token + positional embedding + one transformer block + linear scores.

    In training mode each feature position (never the classification token) is hidden from
    attention with probability ``mask_prob``, BERT-style, so the head cannot lean on one step;
    with ``mask_keep_one`` at least one stays visible.
    """

    def __init__(self, config: RRCommNetConfig):
        super().__init__()
        c = config
        self.mask_prob, self.mask_keep_one = c.mask_prob, c.mask_keep_one
        self.cls_token = nn.Parameter(torch.empty(1, 1, c.d_model))
        self.pos_embedding = nn.Parameter(torch.empty(1, c.feature_steps + 1, c.d_model))
        nn.init.normal_(self.cls_token, std=0.02)
        nn.init.normal_(self.pos_embedding, std=0.02)
        self.input_drop = nn.Dropout(c.dropout)
        self.block = TransformerBlock(
            d_model=c.d_model, num_heads=c.num_heads, ffn_width=c.ffn_width, dropout=c.dropout
        )
        self.classifier = nn.Linear(c.d_model, c.num_classes)

    def sample_key_keep(self, batch: int, steps: int, device: torch.device) -> torch.Tensor | None:
        """Which positions may be attended to: None (all) in eval mode, random in training."""
        if not self.training or self.mask_prob == 0.0:
            return None
        draw = torch.rand(batch, steps, device=device)
        keep_features = draw >= self.mask_prob
        if self.mask_keep_one:  # no extra random draw: other inputs' masks stay as they were
            none = ~keep_features.any(dim=1)
            keep_features[none, draw[none].argmax(dim=1)] = True
        keep_cls = torch.ones(batch, 1, dtype=torch.bool, device=device)
        return torch.cat([keep_cls, keep_features], dim=1)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """``features`` [B, T', d_model] -> message scores [B, num_classes]."""
        batch, steps, _ = features.shape
        if steps + 1 > self.pos_embedding.shape[1]:
            raise ValueError(
                f"{steps} feature steps exceed the {self.pos_embedding.shape[1] - 1} this head was "
                "built for: the clip is longer than the model's num_frames"
            )
        x = torch.cat([self.cls_token.expand(batch, -1, -1).to(features.dtype), features], dim=1)
        x = self.input_drop(x + self.pos_embedding[:, : steps + 1].to(features.dtype))
        x = self.block(x, self.sample_key_keep(batch, steps, features.device))
        return self.classifier(x[:, 0])


class RRCommNet(nn.Module):
    """Clips ``[B, T, 3, H, W]`` -> message scores ``[B, num_classes]`` (logits)."""

    def __init__(self, config: RRCommNetConfig):
        super().__init__()
        self.config = config
        self.backbone = ResNeXt3DBackbone(config)
        self.head = BertHead(config)

    def features(self, clips: torch.Tensor) -> torch.Tensor:
        """Backbone, spatial average pool and L2 normalisation over channels: [B, T', d_model]."""
        if clips.ndim != 5 or clips.shape[2] != 3:
            raise ValueError(
                f"expected clips [batch, frames, 3, height, width], got {tuple(clips.shape)}"
            )
        x = clips.transpose(1, 2)  # [B, 3, T, H, W] for Conv3d
        if self.backbone.conv1.weight.is_contiguous(memory_format=torch.channels_last_3d):
            x = x.contiguous(memory_format=torch.channels_last_3d)
        x = self.backbone(x).mean(dim=(3, 4)).transpose(1, 2)
        return F.normalize(x.float(), dim=-1).to(x.dtype)

    def forward(self, clips: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(clips))


def build_rrcommnet(*, config: RRCommNetConfig) -> RRCommNet:
    """The network for ``config`` with fresh weights (Kaiming convs, N(0, 0.02^2) tokens)."""
    return RRCommNet(config)


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def torch_load_problem(exc: Exception) -> str:
    """A one-line reason why ``torch.load(..., weights_only=True)`` failed, for error messages
    (torch's own advises loading unsafely and filing an issue, which is wrong advice here)."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if "weights only load failed" in text.lower() or "unpickl" in type(exc).__name__.lower():
        return "not a PyTorch checkpoint (or a damaged one)"
    if "PytorchStreamReader failed" in text:
        return "a truncated or damaged checkpoint (its zip archive is incomplete)"
    return text[:200]


def load_pretrained_backbone(model: RRCommNet, path: str | Path) -> dict[str, list[str]]:
    """Load Kinetics 3D ResNeXt weights (3D-ResNets-PyTorch layout) into ``model.backbone``.

    Accepts a bare state dict or one under ``"state_dict"``, keys with or without the
    ``module.`` prefix that ``DataParallel`` adds. The checkpoint's classifier (``fc.*``) and
    the replaced last bottleneck, unless all its shapes fit, are skipped; any other missing key or
    shape mismatch is an error naming the file, since it means the checkpoint does not fit this
    variant. Returns ``{"loaded": [...], "skipped": [...]}``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"pretrained weights not found: {path}")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # pickle errors, truncated files, non-tensor payloads
        raise ValueError(
            f"cannot read pretrained weights {path}: {torch_load_problem(exc)}"
        ) from exc
    state = blob.get("state_dict", blob) if isinstance(blob, dict) else None
    if not isinstance(state, dict):
        raise ValueError(f"{path} holds no state dict")
    state = {k.removeprefix("module."): v for k, v in state.items() if isinstance(v, torch.Tensor)}

    own = model.backbone.state_dict()
    head_prefix = model.backbone.head_block_name + "."
    # The replaced last block is taken whole or not at all (never its counters alone).
    head_fits = all(
        k in state and state[k].shape == v.shape
        for k, v in own.items()
        if k.startswith(head_prefix)
    )
    loaded, skipped, problems = [], [], []
    for key, value in state.items():
        if key not in own or (key.startswith(head_prefix) and not head_fits):
            skipped.append(key)  # fc.*, the replaced last block, blocks this variant lacks
            continue
        if own[key].shape != value.shape:
            problems.append(
                f"{key}: checkpoint {tuple(value.shape)}, model {tuple(own[key].shape)}"
            )
            continue
        own[key] = value
        loaded.append(key)
    missing = [k for k in own if k not in state and not k.startswith(head_prefix)]
    missing = [k for k in missing if not k.endswith("num_batches_tracked")]
    if missing:
        problems.append(
            f"missing from checkpoint: {missing[:5]}{' ...' if len(missing) > 5 else ''}"
        )
    if problems or not loaded:
        detail = "; ".join(problems) or "no key matched"
        raise ValueError(
            f"{path} does not fit this RRCommNet variant: {detail} (--pretrained takes Kinetics "
            f"3D ResNeXt-101 weights for rrcommnet or rrcommnet-skip; to start from an aqua-sim "
            f"run's checkpoint use --init)"
        )
    model.backbone.load_state_dict(own)
    return {"loaded": loaded, "skipped": skipped}
