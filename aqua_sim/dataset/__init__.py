"""The gesture dataset: its format, how clips are planned, rendered in parallel and written, and
the tools that check and export a finished one.

``format`` is the one definition of the layout on disk (names, splits, records, the class
index), shared by the writer, ``validate`` and the trainer's reader. ``plan`` turns messages and
conditions into seeded clip jobs; ``worker`` makes one clip; ``pool`` runs local workers and
``ray_engine`` runs them on a Ray cluster; ``files`` writes atomically; ``outdir`` resumes or
extends what OUT holds; ``generate`` ties them together and ``report`` says what a run did;
``tools`` validates, previews and exports.

Importing this package is cheap; the names below load their module on first use.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "generate_dataset": "generate",
    "GenerationReport": "report",
    "ClipFailure": "report",
    "default_workers": "generate",
    "DatasetError": "format",
    "SPLITS": "format",
    "ClipJob": "plan",
    "plan_jobs": "plan",
    "clip_id": "plan",
    "clip_seed": "plan",
    "scene_seed": "plan",
    "derive_seed": "plan",
    "clip_generators": "plan",
    "drawn_robot_colour": "plan",
    "DEFAULT_SIZE": "plan",
    "DEFAULT_FPS": "plan",
    "LAYERS": "format",
    "validate_dataset": "tools",
    "export_frames": "tools",
    "preview_clip": "tools",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
