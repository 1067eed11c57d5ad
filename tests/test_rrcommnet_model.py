"""RRCommNet's network: shapes of every variant, the parameter count, BERT masking, weights."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import evaluate_cli, train_cli
from aqua_sim.rrcommnet.model import (
    INPUT_NORMS,
    TEMPORAL_SAMPLINGS,
    VARIANTS,
    RRCommNetConfig,
    build_rrcommnet,
    count_parameters,
    get_config,
    load_pretrained_backbone,
)

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _bottleneck_params(cin: int, inner: int, cout: int, cardinality: int, stride: int) -> int:
    convs = cin * inner + inner * (inner // cardinality) * 27 + inner * cout
    norms = 2 * (inner + inner + cout)
    projection = cin * cout + 2 * cout if stride != 1 or cin != cout else 0
    return convs + norms + projection


def expected_parameters(c: RRCommNetConfig) -> int:
    """Parameters of the architecture as the paper describes it, counted by hand."""
    total = 3 * c.stem_channels * 7**3 + 2 * c.stem_channels  # conv1 7x7x7 + bn1
    cin = c.stem_channels
    for stage, blocks in enumerate(c.blocks_per_stage):
        for index in range(blocks):
            inner, cout = c.inner_widths[stage], c.out_widths[stage]
            if stage == len(c.blocks_per_stage) - 1 and index == blocks - 1:
                inner, cout = c.head_block_inner_width, c.d_model  # the 512-channel last block
            stride = 2 if stage > 0 and index == 0 else 1
            total += _bottleneck_params(cin, inner, cout, c.cardinality, stride)
            cin = cout
    d, f = c.d_model, c.ffn_width
    halvings = len(c.blocks_per_stage) - c.keep_time_stages
    steps = -(-c.num_frames // 2**halvings)  # ceil halving per time stride
    total += d + (steps + 1) * d  # classification token, positional embedding
    total += 2 * 2 * d  # two layer norms
    total += 3 * d * d + 3 * d + d * d + d  # q, k, v and output projections
    total += d * f + f + f * d + d  # FFN 512 -> 2048 -> 512
    total += d * c.num_classes + c.num_classes  # classifier on the classification token
    return total


def _meta_model(config: RRCommNetConfig):
    with torch.device("meta"):
        return build_rrcommnet(config=config)


def test_full_rrcommnet_parameter_count():
    config = get_config("rrcommnet", num_classes=15)
    model = _meta_model(config)
    assert count_parameters(model) == expected_parameters(config)
    # 44.20 M backbone (ResNeXt-101 with the authors' 2048->256->512 last bottleneck) + 3.16 M
    # head. A quoted "about 52 M" (51.8 M) matches keeping the full 2048-channel block and
    # adding a 2048->512 linear map, which is not the authors' design.
    assert count_parameters(model) == 47_359_439
    assert count_parameters(model.head) == 3_163_151


def test_backbone_is_hara_resnext101():
    """With its original last block and a 400-way classifier, the backbone is Hara et al.'s
    3D ResNeXt-101, which their paper lists at 48.34 M parameters."""
    config = get_config("rrcommnet", num_classes=15, d_model=2048, head_block_inner_width=1024)
    backbone = _meta_model(config).backbone
    assert round((count_parameters(backbone) + 2048 * 400 + 400) / 1e6, 2) == 48.34


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_every_variant_scores_tiny_clips(name):
    config = get_config(name, num_classes=5)
    assert count_parameters(_meta_model(config)) == expected_parameters(config)
    torch.manual_seed(0)
    model = build_rrcommnet(config=config).eval()
    frames, size = (config.num_frames, config.crop_px) if name == "rrcommnet-tiny" else (16, 32)
    with torch.no_grad():
        scores = model(torch.randn(2, frames, 3, size, size))
    assert scores.shape == (2, 5)
    assert torch.isfinite(scores).all()


def test_skip_variant_is_the_same_window_every_other_frame():
    full, skip = VARIANTS["rrcommnet"], VARIANTS["rrcommnet-skip"]
    assert (full.num_frames, full.frame_step, skip.num_frames, skip.frame_step) == (64, 1, 32, 2)
    assert full.window_frames == skip.window_frames == 64
    assert full.crop_px == skip.crop_px == 112
    assert full.feature_steps == 4 and skip.feature_steps == 2
    assert dataclasses.replace(skip, num_frames=64, frame_step=1) == full


def test_features_are_one_normalised_vector_per_time_step():
    config = get_config("rrcommnet-cpu", num_classes=3)
    model = build_rrcommnet(config=config).eval()
    with torch.no_grad():
        features = model.features(
            torch.randn(1, config.num_frames, 3, config.crop_px, config.crop_px)
        )
    assert features.shape == (1, config.feature_steps, config.d_model)
    torch.testing.assert_close(features.norm(dim=-1), torch.ones(1, config.feature_steps))


def test_the_stem_trains_in_float32_under_cpu_bfloat16_autocast():
    """oneDNN's bfloat16 weight gradient of the 3-channel 7x7x7 stem corrupts the heap for some
    shapes (seen at 4 frames on an AVX-512 BF16 CPU: the process aborts or hangs), so under CPU
    bfloat16 autocast the stem computes in float32 when a gradient may follow and in bfloat16
    for inference; a training step at 4 frames completes."""
    config = get_config("rrcommnet-tiny", num_classes=3, num_frames=4)
    model = build_rrcommnet(config=config).train().to(memory_format=torch.channels_last_3d)
    clips = torch.randn(3, 4, 3, 48, 48)
    stem_input = clips.transpose(1, 2)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        assert model.backbone.stem_conv(stem_input).dtype == torch.float32
        with torch.no_grad():
            assert model.backbone.stem_conv(stem_input).dtype == torch.bfloat16
        loss = torch.nn.functional.cross_entropy(model(clips).float(), torch.tensor([0, 1, 2]))
    loss.backward()
    grad = model.backbone.conv1.weight.grad
    assert grad is not None and grad.isfinite().all() and grad.abs().sum() > 0


@pytest.mark.parametrize("keep, steps", [(0, 1), (1, 2), (2, 4), (4, 16)])
def test_keeping_time_in_the_last_stages_leaves_more_feature_steps(keep, steps):
    """rrcommnet-cpu at 16 frames: each layer that keeps time doubles the BERT head's input."""
    config = get_config("rrcommnet-cpu", num_classes=3, num_frames=16, keep_time_stages=keep)
    assert config.feature_steps == steps
    assert count_parameters(_meta_model(config)) == expected_parameters(config)
    torch.manual_seed(0)
    model = build_rrcommnet(config=config).eval()
    with torch.no_grad():
        features = model.features(torch.randn(1, 16, 3, 32, 32))
    assert features.shape == (1, steps, config.d_model)
    # Only the positional embedding depends on it: backbone weights load across settings.
    plain = build_rrcommnet(config=dataclasses.replace(config, keep_time_stages=0))
    plain.backbone.load_state_dict(model.backbone.state_dict())


def test_keep_time_stages_out_of_range_is_refused():
    with pytest.raises(ValueError, match=r"keep_time_stages must lie in 0\.\.4"):
        get_config("rrcommnet-cpu", num_classes=3, keep_time_stages=5)


def test_masking_only_in_training_and_never_the_classification_token():
    config = get_config(
        "rrcommnet-tiny", num_classes=3, mask_prob=0.5, dropout=0.0, num_frames=64
    )  # 8 feature steps
    head = build_rrcommnet(config=config).head
    features = torch.randn(4, config.feature_steps, config.d_model)
    head.train()
    torch.manual_seed(0)
    keep = torch.stack(
        [head.sample_key_keep(4, config.feature_steps, torch.device("cpu")) for _ in range(50)]
    )
    assert keep[..., 0].all()  # the classification token is always attended to
    assert 0.4 < 1.0 - keep[..., 1:].float().mean() < 0.6  # about mask_prob of the features
    outputs = [head(features) for _ in range(4)]
    assert any(not torch.equal(outputs[0], o) for o in outputs[1:])  # masks differ per call
    head.eval()
    assert head.sample_key_keep(4, config.feature_steps, torch.device("cpu")) is None
    assert torch.equal(head(features), head(features))


def test_masking_leaves_at_least_one_feature_step_visible():
    config = get_config("rrcommnet-tiny", num_classes=3, mask_prob=0.5, num_frames=32)
    assert config.feature_steps == 4
    guarded = build_rrcommnet(config=config).head.train()
    legacy = build_rrcommnet(config=dataclasses.replace(config, mask_keep_one=False)).head.train()
    cpu = torch.device("cpu")
    torch.manual_seed(0)
    kept = guarded.sample_key_keep(4000, 4, cpu)[:, 1:]
    torch.manual_seed(0)
    old = legacy.sample_key_keep(4000, 4, cpu)[:, 1:]
    blind = ~old.any(dim=1)  # about 0.5^4 of the inputs had every step masked
    assert 150 < int(blind.sum()) < 350
    assert kept.any(dim=1).all() and (kept[blind].sum(dim=1) == 1).all()
    assert torch.equal(kept[~blind], old[~blind])  # the same draws: other masks unchanged
    # rrcommnet-tiny at its 8 frames has one feature step, as rrcommnet-cpu at 16: never hidden.
    one_step = get_config("rrcommnet-tiny", num_classes=3, mask_prob=0.5)
    assert one_step.feature_steps == 1
    head = build_rrcommnet(config=one_step).head.train()
    assert head.sample_key_keep(100, 1, cpu).all()


def test_checkpoints_from_before_the_masking_guard_keep_their_masking():
    stored = get_config("rrcommnet-tiny", num_classes=3).to_dict()
    assert RRCommNetConfig.from_dict(stored).mask_keep_one
    del stored["mask_keep_one"]
    assert not RRCommNetConfig.from_dict(stored).mask_keep_one


def test_clip_longer_than_the_model_is_refused():
    config = get_config("rrcommnet-tiny", num_classes=3)
    model = build_rrcommnet(config=config).eval()
    too_long = torch.randn(1, 4 * config.num_frames, 3, config.crop_px, config.crop_px)
    with pytest.raises(ValueError, match="longer than the model"):
        model(too_long)


def test_config_round_trip_and_validation():
    config = get_config("rrcommnet-cpu", num_classes=15)
    assert RRCommNetConfig.from_dict(config.to_dict()) == config
    with pytest.raises(ValueError, match="unknown model"):
        get_config("resnet-50", num_classes=15)
    with pytest.raises(ValueError, match="cardinality"):
        get_config("rrcommnet", num_classes=15, inner_widths=(100, 256, 512, 1024))
    with pytest.raises(ValueError, match="unknown RRCommNet config fields"):
        RRCommNetConfig.from_dict({**config.to_dict(), "depth": 101})
    with pytest.raises(ValueError, match=r"unknown input_norm 'gray'.*'dataset', 'clip'"):
        get_config("rrcommnet-cpu", num_classes=15, input_norm="gray")
    # A checkpoint written before the option existed reads as the paper's normalisation.
    old = {k: v for k, v in config.to_dict().items() if k != "input_norm"}
    assert RRCommNetConfig.from_dict(old).input_norm == "dataset"
    with pytest.raises(ValueError, match=r"unknown temporal_sampling 'all'.*'window', 'whole'"):
        get_config("rrcommnet-cpu", num_classes=15, temporal_sampling="all")
    old = {k: v for k, v in config.to_dict().items() if k != "temporal_sampling"}
    assert RRCommNetConfig.from_dict(old).temporal_sampling == "window"
    with pytest.raises(ValueError, match="num_frames must be at least 1, got 0"):
        get_config("rrcommnet-cpu", num_classes=15, num_frames=0)
    with pytest.raises(ValueError, match="crop_px must be at least 16, got 8"):
        get_config("rrcommnet-cpu", num_classes=15, crop_px=8)


def test_cli_lists_the_variants():
    assert set(train_cli.MODEL_NAMES) == set(VARIANTS)
    assert train_cli.VARIANT_INPUTS == {
        name: (c.num_frames, c.input_norm, c.temporal_sampling, c.crop_px)
        for name, c in VARIANTS.items()
    }
    assert train_cli.variant_defaults("num_frames") == (
        "64 for rrcommnet; 32 for rrcommnet-skip and rrcommnet-cpu; 8 for rrcommnet-tiny"
    )
    assert train_cli.INPUT_NORMS == INPUT_NORMS
    assert train_cli.TEMPORAL_SAMPLINGS == TEMPORAL_SAMPLINGS
    assert evaluate_cli.TEST_CROPS == rdata.TEST_CROPS


# --- pretrained weights in the 3D-ResNets-PyTorch layout ---------------------------------------


def hara_layout_keys(c: RRCommNetConfig) -> dict[str, tuple[int, ...]]:
    """Keys and shapes of a 3D-ResNets-PyTorch ResNeXt checkpoint of this depth and width
    (original last block and a 400-way classifier), written out from that layout."""
    keys = {"conv1.weight": (c.stem_channels, 3, 7, 7, 7)}

    def bn(prefix, ch):
        for name in ("weight", "bias", "running_mean", "running_var"):
            keys[f"{prefix}.{name}"] = (ch,)
        keys[f"{prefix}.num_batches_tracked"] = ()

    bn("bn1", c.stem_channels)
    cin = c.stem_channels
    for s, blocks in enumerate(c.blocks_per_stage):
        inner, cout = c.inner_widths[s], c.out_widths[s]
        for b in range(blocks):
            p = f"layer{s + 1}.{b}"
            keys[f"{p}.conv1.weight"] = (inner, cin, 1, 1, 1)
            bn(f"{p}.bn1", inner)
            keys[f"{p}.conv2.weight"] = (inner, inner // c.cardinality, 3, 3, 3)
            bn(f"{p}.bn2", inner)
            keys[f"{p}.conv3.weight"] = (cout, inner, 1, 1, 1)
            bn(f"{p}.bn3", cout)
            if b == 0:
                keys[f"{p}.downsample.0.weight"] = (cout, cin, 1, 1, 1)
                bn(f"{p}.downsample.1", cout)
            cin = cout
    keys["fc.weight"], keys["fc.bias"] = (400, cin), (400,)
    return keys


def _random_state(shapes: dict, prefix: str = "") -> dict:
    g = torch.Generator().manual_seed(1)
    return {
        prefix + k: (torch.randn(s, generator=g) if s else torch.tensor(7))
        for k, s in shapes.items()
    }


@pytest.mark.parametrize("prefix", ["", "module."])
def test_pretrained_loader_maps_a_3d_resnets_checkpoint(tmp_path, prefix):
    # Widths where the original last block differs from the 512-style head block, as in the
    # full model, but small enough for a test.
    config = get_config("rrcommnet-tiny", num_classes=3, d_model=32)
    state = _random_state(hara_layout_keys(config), prefix)
    path = tmp_path / "resnext-kinetics.pth"
    torch.save({"epoch": 200, "arch": "resnext-101", "state_dict": state}, path)

    model = build_rrcommnet(config=config)
    head_block = model.backbone.head_block_name
    report = load_pretrained_backbone(model, path)
    own = model.backbone.state_dict()
    loaded = [k.removeprefix(prefix) for k in state]
    for key in loaded:
        if key.startswith("fc.") or key.startswith(head_block + "."):
            continue
        assert torch.equal(own[key], state[prefix + key]), key
    assert set(report["skipped"]) >= {"fc.weight", "fc.bias"}
    assert any(k.startswith(head_block + ".") for k in report["skipped"])  # replaced last block
    assert not any(k.startswith(head_block + ".") for k in report["loaded"])


def test_pretrained_loader_refuses_a_checkpoint_that_does_not_fit(tmp_path):
    small = get_config("rrcommnet-tiny", num_classes=3)
    wider = dataclasses.replace(small, stem_channels=16)
    path = tmp_path / "other.pth"
    torch.save(_random_state(hara_layout_keys(wider)), path)
    with pytest.raises(ValueError, match=r"other\.pth does not fit.*conv1\.weight.*use --init"):
        load_pretrained_backbone(build_rrcommnet(config=small), path)
    with pytest.raises(FileNotFoundError, match="missing.pth"):
        load_pretrained_backbone(build_rrcommnet(config=small), tmp_path / "missing.pth")
    (tmp_path / "junk.pth").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match=r"junk\.pth: not a PyTorch checkpoint"):
        load_pretrained_backbone(build_rrcommnet(config=small), tmp_path / "junk.pth")
    (tmp_path / "cut.pth").write_bytes(path.read_bytes()[:1000])
    with pytest.raises(ValueError, match=r"cut\.pth: a truncated or damaged checkpoint"):
        load_pretrained_backbone(build_rrcommnet(config=small), tmp_path / "cut.pth")
