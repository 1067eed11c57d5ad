"""The RRCommNet recognizer (Enan et al., IROS 2022), trained on aqua-sim's generated clips.

Split like nanoGPT: ``model`` (network and config, no I/O but the pretrained-weight loader),
``data`` (dataset reader, decoding, transforms), ``options`` (what a run is), ``train``
(set-up, resume, loop), ``run_data`` (a run's split, frame cache and loader), ``epoch`` (one
epoch's training and validation passes), ``checkpoint`` (writing and reading them),
``distributed`` (several processes under torchrun), ``recipes`` (recipe files for
``--config``), ``evaluate`` (the paper's 10-crop protocol and metrics; ensembles of saved
reports), ``compare`` (paired comparison of two saved reports), ``runtime`` (device,
precision, allocator), and the subcommands: ``train_cli`` (``aqua-sim train``) and
``evaluate_cli`` (``evaluate | ensemble | compare | predict``), registered by ``cli`` with the
flags they share, ``stream_cli`` (``predict --stream``, ``evaluate --conversations``) and
``export_cli`` (``export``).

Importing this package does not import torch; the names below load their module on first use.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "RRCommNet": "model",
    "RRCommNetConfig": "model",
    "VARIANTS": "model",
    "DEFAULT_CPU_VARIANT": "model",
    "build_rrcommnet": "model",
    "get_config": "model",
    "load_pretrained_backbone": "model",
    "open_dataset": "data",
    "TrainOptions": "train",
    "load_checkpoint": "train",
    "model_from_checkpoint": "train",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
