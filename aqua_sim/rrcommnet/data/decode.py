"""Decoding clips with PyAV, straight to a small working size (short side ``crop_px / 0.875``,
e.g. 128 px for 112 px crops, as the 3D-CNN recipes resize before cropping), which keeps
decoding cheap enough for DataLoader workers on a CPU.
"""

from __future__ import annotations

from pathlib import Path

import av
import numpy as np
from av.video.reformatter import VideoReformatter

from aqua_sim.rrcommnet.data.reader import VideoDecodeError

TEST_RESIZE_RATIO = 0.875  # crop_px / working short side, e.g. 112 / 128


def working_size(width: int, height: int, crop_px: int) -> tuple[int, int]:
    """Frame size (w, h) to decode to: short side ``crop_px / 0.875``, aspect kept.

    Never larger than the source, unless the source is smaller than a crop: then its short
    side is scaled up to ``crop_px``.
    """
    short = min(width, height)
    target = max(crop_px, min(short, int(round(crop_px / TEST_RESIZE_RATIO))))
    scale = target / short
    return max(crop_px, int(round(width * scale))), max(crop_px, int(round(height * scale)))


def decode_all_frames(path: Path, *, crop_px: int) -> np.ndarray:
    """Every frame of ``path`` at working size, uint8 ``[n, h, w, 3]`` (clips without metadata)."""
    return decode_frames(path, None, crop_px=crop_px)


def decode_frames(path: Path, indices: np.ndarray | None, *, crop_px: int) -> np.ndarray:
    """Frames ``indices`` of ``path`` (any order, repeats; None: all), uint8 ``[n, h, w, 3]``.

    Decodes sequentially up to the last index needed (clips are one GOP long, so seeking would
    not help), resizing each kept frame in libswscale to the working size.
    """
    if indices is not None:
        indices = np.asarray(indices, dtype=np.int64)
    wanted = None if indices is None else set(indices.tolist())
    last = None if indices is None else int(indices.max())
    kept: dict[int, np.ndarray] = {}
    decoded = 0
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise VideoDecodeError(f"{path} has no video stream")
            stream = container.streams.video[0]
            stream.thread_count = 1  # one DataLoader worker per core already
            # Our own single-threaded scaler: swscale's default thread pool, once made in a
            # parent, deadlocks DataLoader workers forked from it.
            scaler = VideoReformatter()
            size = None
            for i, frame in enumerate(container.decode(stream)):
                decoded = i + 1
                if size is None:
                    size = working_size(frame.width, frame.height, crop_px)
                if wanted is None or i in wanted:
                    kept[i] = scaler.reformat(
                        frame,
                        width=size[0],
                        height=size[1],
                        format="rgb24",
                        interpolation="AREA",
                        threads=1,
                    ).to_ndarray()
                if last is not None and i >= last:
                    break
    except av.FFmpegError as exc:
        raise VideoDecodeError(f"cannot decode {path}: {exc}") from exc
    if indices is None:
        if not kept:
            raise VideoDecodeError(f"{path} holds no decodable frame")
        return np.stack([kept[i] for i in range(decoded)])
    if last not in kept:
        raise VideoDecodeError(
            f"{path} decodes to {decoded} frames, frame {last} needed (metadata says more)"
        )
    return np.stack([kept[i] for i in indices.tolist()])
