"""``aqua-sim export``: a trained checkpoint as an ONNX file for a robot-side runtime, or as a
compact float16 checkpoint (the form the bundled model ships in)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from aqua_sim.rrcommnet.cli import user_error


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export",
        help="export a trained checkpoint to ONNX (onnxruntime, TensorRT, a robot's CPU), or "
        "as a compact float16 checkpoint",
        description="--onnx: write the network of a checkpoint as ONNX: normalised crops "
        "[batch, frames, 3, crop, crop] in, message scores out (the input `predict` feeds it; "
        "docs/export.md says how to make it from camera frames). Class names, frames, crop "
        "size and normalisation go into the file's metadata under 'aqua_sim'. Then onnxruntime "
        "runs the file on a random batch and the largest difference from torch is printed. "
        "Needs the export extra: pip install 'aqua_sim[export]'. --compact: write the "
        "checkpoint without its optimizer state and with float16 weights (the form of the "
        "bundled model); it loads wherever a run's checkpoint does.",
    )
    p.add_argument(
        "--checkpoint",
        help="best.pt or last.pt of a run (default: the bundled rrcommnet-cpu model)",
    )
    p.add_argument("--onnx", metavar="OUT.onnx", help="ONNX file to write")
    p.add_argument(
        "--compact", metavar="OUT.pt", help="compact float16 checkpoint to write (weights_only)"
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=1e-4,
        help="largest score difference onnxruntime may show against torch on the check batch; "
        "exit status 1 above it (default 1e-4)",
    )
    p.set_defaults(handler=_export)


def _export(args: argparse.Namespace) -> int:
    from aqua_sim.rrcommnet import export
    from aqua_sim.rrcommnet.checkpoint import (
        atomic_torch_save,
        checkpoint_or_bundled,
        compact_checkpoint,
    )
    from aqua_sim.rrcommnet.train import load_checkpoint, model_from_checkpoint

    try:
        if not (args.onnx or args.compact):
            raise ValueError("export needs --onnx OUT.onnx, --compact OUT.pt, or both")
        if args.onnx and Path(args.onnx).suffix.lower() != ".onnx":
            raise ValueError(f"--onnx {args.onnx}: the file name must end in .onnx")
        if args.compact and Path(args.compact).suffix.lower() != ".pt":
            raise ValueError(f"--compact {args.compact}: the file name must end in .pt")
        source = checkpoint_or_bundled(args.checkpoint)
        ckpt = load_checkpoint(source)
        model, classes = model_from_checkpoint(ckpt, source)
        if args.compact:
            out = Path(args.compact)
            atomic_torch_save(compact_checkpoint(ckpt, source=str(source)), out)
            print(f"{out}: {out.stat().st_size / 1e6:.1f} MB, float16 weights of {source}")
        if not args.onnx:
            return 0
        out = Path(args.onnx)
        print(f"exporting {source} to {out} ...", file=sys.stderr)
        export.export_onnx(model, classes, out)
        difference = check_export(model, export.OnnxRecognizer(out))
    except (ImportError, OSError, ValueError) as exc:
        return user_error(exc)
    c = model.config
    size_mb = out.stat().st_size / 1e6
    print(
        f"{out}: {size_mb:.1f} MB, input [batch, {c.num_frames}, 3, {c.crop_px}, {c.crop_px}] "
        f"({c.input_norm} normalisation), {len(classes)} classes; onnxruntime vs torch: largest "
        f"score difference {difference:.2e} on a random batch of 2"
    )
    return 0 if difference <= args.tolerance else 1


def check_export(model, recognizer, *, batch: int = 2, seed: int = 0) -> float:
    """Largest absolute difference of the scores of torch and onnxruntime on random input."""
    import torch

    c = model.config
    generator = torch.Generator().manual_seed(seed)
    clips = torch.randn(batch, c.num_frames, 3, c.crop_px, c.crop_px, generator=generator)
    with torch.no_grad():
        expected = model(clips)
    return float((recognizer(clips) - expected).abs().max())
