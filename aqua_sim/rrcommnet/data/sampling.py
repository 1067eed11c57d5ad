"""Which frames a sample takes: training windows (or whole clips), the test protocol's chunks.

Randomness comes from the generator passed in, which callers draw from ``(seed, epoch, clip
index)`` only, so an epoch draws the same frames whatever the number of workers or a resume.
"""

from __future__ import annotations

import numpy as np

from aqua_sim.rrcommnet.model import TEMPORAL_SAMPLINGS


def training_window(clip_frames: int, *, num_frames: int, frame_step: int, rng) -> np.ndarray:
    """A random window of ``num_frames * frame_step`` source frames, every ``frame_step``-th.

    Clips shorter than the window loop (frame indices wrap around), as the clip is one gesture.
    """
    span = num_frames * frame_step
    start = int(rng.integers(0, max(clip_frames - span, 0) + 1))
    return (start + np.arange(0, span, frame_step)) % clip_frames


def whole_clip_frames(
    clip_frames: int, *, num_frames: int, rng=None, phase: float = 0.5
) -> np.ndarray:
    """``num_frames`` frames spread over the whole clip: one per equal segment, in order.

    With ``rng`` a random frame of each segment (training), without it the frame at ``phase``
    (0 <= phase < 1) of each segment, by default the middle one (test).
    A clip shorter than ``num_frames`` repeats frames, which keeps time order.
    """
    if not 0.0 <= phase < 1.0:
        raise ValueError(f"phase must be in [0, 1), got {phase}")
    edges = np.linspace(0.0, clip_frames, num_frames + 1)
    offsets = phase if rng is None else rng.random(num_frames)
    positions = edges[:-1] + offsets * np.diff(edges)
    return np.minimum(positions.astype(np.int64), clip_frames - 1)


def training_indices(
    clip_frames: int, *, num_frames: int, frame_step: int, sampling: str, rng
) -> np.ndarray:
    """The source frames of one training input under ``sampling`` (model.TEMPORAL_SAMPLINGS)."""
    if sampling == "window":
        return training_window(clip_frames, num_frames=num_frames, frame_step=frame_step, rng=rng)
    if sampling == "whole":
        return whole_clip_frames(clip_frames, num_frames=num_frames, rng=rng)
    raise _unknown_sampling(sampling)


def _unknown_sampling(sampling: str) -> ValueError:
    return ValueError(f"unknown temporal_sampling {sampling!r}; choose one of {TEMPORAL_SAMPLINGS}")


def check_test_phases(sampling: str, phases: int) -> None:
    """Refuse a ``phases`` count that ``test_chunks`` cannot honour under ``sampling``."""
    if isinstance(phases, bool) or not isinstance(phases, int) or phases < 1:
        raise ValueError(f"phases must be a whole number >= 1, got {phases!r}")
    if phases != 1 and sampling != "whole":
        raise ValueError(
            "phases apply to models trained with temporal_sampling 'whole' (--temporal-sampling "
            f"whole); this one uses {sampling!r}, whose windows already cover every frame"
        )


def test_chunks(
    clip_frames: int,
    *,
    num_frames: int,
    frame_step: int,
    sampling: str = "window",
    phases: int = 1,
) -> list[np.ndarray]:
    """The inputs that cover a clip at test time, as source frame indices.

    ``window``: the whole clip as consecutive windows, the last aligned to the clip's end; a
    clip shorter than one window gives one looped window. ``whole``: ``phases`` inputs, input
    k the frame at (k + 0.5) / phases of each of ``num_frames`` equal segments (one input, the
    middle frames, by default; more phases see more of every segment, as windows see every
    frame). ``phases`` applies to ``whole`` only.
    """
    check_test_phases(sampling, phases)
    if sampling == "whole":
        return [
            whole_clip_frames(clip_frames, num_frames=num_frames, phase=(k + 0.5) / phases)
            for k in range(phases)
        ]
    if sampling != "window":
        raise _unknown_sampling(sampling)
    span = num_frames * frame_step
    if clip_frames <= span:
        return [np.arange(0, span, frame_step) % clip_frames]
    starts = list(range(0, clip_frames - span + 1, span))
    if starts[-1] + span < clip_frames:
        starts.append(clip_frames - span)
    return [s + np.arange(0, span, frame_step) for s in starts]


def model_test_chunks(clip_frames: int, config, *, phases: int = 1) -> list[np.ndarray]:
    """``test_chunks`` with the frames, step and sampling a model config (``RRCommNetConfig``)
    says, so validation and the test protocol read the same inputs."""
    return test_chunks(
        clip_frames,
        num_frames=config.num_frames,
        frame_step=config.frame_step,
        sampling=config.temporal_sampling,
        phases=phases,
    )
