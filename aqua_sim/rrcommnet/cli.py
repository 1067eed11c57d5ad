"""``aqua-sim train``, ``evaluate``, ``ensemble``, ``compare`` and ``predict``: the registry,
and the flags and error line their modules share.

``train_cli`` holds train, ``evaluate_cli`` evaluate, ensemble, compare and predict;
``stream_cli`` adds predict --stream and evaluate --conversations, ``export_cli`` export.
Handlers import torch and the trainer inside the handler, so ``aqua-sim --help`` stays instant.
Bad input (a missing dataset or checkpoint, classes that differ from the checkpoint's, a
corrupt video) ends with one line naming the file and exit status 2, not a traceback.
"""

from __future__ import annotations

import argparse
import sys


def register(subparsers) -> None:
    """Adds ``train``, ``evaluate``, ``ensemble``, ``compare`` and ``predict``."""
    # Imported here, not above: both import this module's add_runtime_arguments and user_error.
    from aqua_sim.rrcommnet import evaluate_cli, train_cli

    train_cli.register(subparsers)
    evaluate_cli.register(subparsers)


def add_runtime_arguments(p: argparse.ArgumentParser) -> None:
    """--bf16 / --fp32, --device and --threads, shared by train, evaluate and predict."""
    precision = p.add_mutually_exclusive_group()
    precision.add_argument(
        "--bf16",
        action="store_true",
        help="CPU: bfloat16 autocast where the CPU has native bfloat16 (x86 AVX-512 BF16 or "
        "AMX), 1.1-2.4x faster; off by default, because with torch 2.13's oneDNN it made training "
        "diverge or crash on an AVX-512 BF16 AMD EPYC (Zen 4); elsewhere float32 is used anyway. "
        "CUDA always uses AMP",
    )
    precision.add_argument(
        "--fp32",
        action="store_true",
        help="CPU: float32 (the default; kept so that older commands run unchanged)",
    )
    p.add_argument("--device", default="auto", help="auto (CUDA when present), cpu, cuda, cuda:N")
    p.add_argument(
        "--threads",
        type=int,
        default=0,
        help="torch CPU threads (default 0: one per core; 1 is faster on a busy machine)",
    )


def user_error(exc: Exception | str) -> int:
    """Print ``error: <exc>`` on stderr and return exit status 2: input the user can fix."""
    print(f"error: {exc}", file=sys.stderr)
    return 2
