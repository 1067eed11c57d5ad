"""Encode and decode the dataset's videos: H.264 (libx264, yuv420p) in MP4, through PyAV.

H.264 yuv420p in MP4 with the index at the front (``+faststart``) is what browsers, Hugging
Face's viewer, torchvision and decord all read. The bytes are a pure function of the frames (one
encoder thread, bit-exact container flags, our own RGB -> YUV conversion, x264's macroblock tree
off because it reads uninitialised memory), in any process, so a resumed dataset rendered by
other worker processes equals an uninterrupted one. A video
is written under a temporary name beside its destination and renamed only once it is complete:
a file named ``*.mp4`` is always a whole video.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Iterator
from fractions import Fraction
from pathlib import Path

import av
import numpy as np

from aqua_sim.config import check_fps

CODEC = "libx264"
PIX_FMT = "yuv420p"
# Chosen on a rendered 320 x 256 reef clip, whose sensor noise makes every frame costly (one
# core, frames/s, KiB per 6 s clip, mean absolute error against the rendered frames):
#   veryfast CRF 18: 241, 2897, 6.29    superfast CRF 23: 511, 1535, 6.50
#   ultrafast CRF 18: 897, 4261, 6.31   ultrafast CRF 23: 1366, 1591, 6.63
# The error is mostly the 4:2:0 chroma subsampling, so a higher CRF costs little.
PRESET = "ultrafast"
CRF = 23
CONTAINER_OPTIONS = {"movflags": "+faststart", "fflags": "+bitexact"}
# x264's macroblock tree reads memory it never wrote (seen on short clips: the same frames gave
# different bytes in processes with different heap contents); without it the output is a pure
# function of the frames, at a small cost in bits for the same quality.
X264_PARAMS = "mbtree=0"
# BT.601 ("SMPTE 170M"), limited range: what decoders assume for untagged SD video, and tagged.
_AVCOL_SMPTE170M = 6  # AVColorPrimaries / AVColorTransferCharacteristic / AVColorSpace
_AVCOL_RANGE_MPEG = 1


def rgb_to_yuv420p(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (3H/2, W) uint8 planar YUV 4:2:0, BT.601 limited range.

    OpenCV's fixed-point conversion gives the same bytes whatever the buffer's alignment or
    the thread count, so the encoder always sees the same input for the same frame.
    """
    import cv2

    return cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2YUV_I420)


def frame_rate(fps: float) -> Fraction:
    """The exact rational rate for ``fps`` (30 -> 30/1, 29.97 -> 30000/1001, 12.5 -> 25/2)."""
    fps = check_fps(fps)
    ntsc = round(fps * 1.001)
    if ntsc > 0 and abs(fps - ntsc / 1.001) < 5e-3 and abs(fps - ntsc) > 5e-3:
        return Fraction(ntsc * 1000, 1001)  # the NTSC family: 23.976, 29.97, 59.94
    return Fraction(fps).limit_denominator(1000)


def temporary_path(dest: Path) -> Path:
    """Where ``dest`` is written before the rename: same folder, hidden, not ``*.mp4``."""
    return dest.with_name(f".{dest.name}.{os.getpid()}.tmp")


class VideoWriter:
    """Writes RGB frames to ``path`` as H.264 MP4; the file appears only on :meth:`close`.

    Use as a context manager: leaving the block normally renames the finished file into place;
    leaving it with an exception deletes the partial file and leaves ``path`` untouched.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        width: int,
        height: int,
        fps: float,
        crf: int = CRF,
        preset: str = PRESET,
    ):
        if width <= 0 or height <= 0 or width % 2 or height % 2:
            raise ValueError(f"video size {width}x{height}: H.264 yuv420p needs even sides > 0")
        self.path = Path(path)
        self.width, self.height = int(width), int(height)
        self.num_frames = 0
        self._tmp = self._open_target()
        self._container = av.open(str(self._tmp), "w", format="mp4", options=CONTAINER_OPTIONS)
        stream = self._container.add_stream(CODEC, rate=frame_rate(fps))
        stream.width, stream.height, stream.pix_fmt = self.width, self.height, PIX_FMT
        stream.codec_context.thread_count = 1
        cc = stream.codec_context
        cc.color_primaries = cc.color_trc = cc.colorspace = _AVCOL_SMPTE170M
        cc.color_range = _AVCOL_RANGE_MPEG
        stream.options = {
            "preset": preset,
            "crf": str(crf),
            "threads": "1",
            "x264-params": X264_PARAMS,
        }
        self._stream = stream
        self._done = False

    def write(self, rgb: np.ndarray) -> None:
        """Append one (height, width, 3) uint8 RGB frame."""
        if rgb.dtype != np.uint8 or rgb.shape != (self.height, self.width, 3):
            raise ValueError(
                f"frame {self.num_frames} of {self.path.name}: expected uint8 "
                f"({self.height}, {self.width}, 3), got {rgb.dtype} {rgb.shape}"
            )
        frame = av.VideoFrame.from_ndarray(rgb_to_yuv420p(rgb), format="yuv420p")
        frame.pts = self.num_frames
        self._container.mux(self._stream.encode(frame))
        self.num_frames += 1

    def close(self) -> Path:
        """Flush the encoder, finish the MP4 and rename it to :attr:`path`."""
        if self._done:
            return self.path
        if self.num_frames == 0:
            self.abort()
            raise ValueError(f"{self.path.name}: a video needs at least one frame")
        self._container.mux(self._stream.encode(None))
        self._container.close()
        self._done = True
        return self._commit()

    def _open_target(self) -> Path:
        """Where the encoder writes (the muxer reopens it by name for ``+faststart``)."""
        return temporary_path(self.path)

    def _commit(self) -> Path:
        fd = os.open(self._tmp, os.O_RDONLY)
        try:
            os.fsync(fd)  # the bytes are on disk before the name says the video is complete
        finally:
            os.close(fd)
        os.replace(self._tmp, self.path)
        return self.path

    def _discard(self) -> None:
        self._tmp.unlink(missing_ok=True)

    def abort(self) -> None:
        """Drop the partial file; :attr:`path` is left as it was."""
        if self._done:
            return
        self._done = True
        try:
            self._container.close()
        except Exception:  # noqa: BLE001 - the partial file is deleted either way
            pass
        self._discard()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


class VideoEncoder(VideoWriter):
    """A :class:`VideoWriter` whose MP4 stays in memory: after :meth:`close` (or the ``with``
    block) :attr:`data` holds the bytes :class:`VideoWriter` would have written.

    The muxer needs a file it can reopen by name (``+faststart``), so on Linux the file is
    anonymous (``memfd``: gone with the process, however it ends); elsewhere it is a temporary
    file, deleted once read.
    """

    def __init__(
        self, *, width: int, height: int, fps: float, crf: int = CRF, preset: str = PRESET
    ):
        self._fd: int | None = None
        self.data: bytes | None = None
        super().__init__("clip.mp4", width=width, height=height, fps=fps, crf=crf, preset=preset)

    def _open_target(self) -> Path:
        if hasattr(os, "memfd_create") and os.path.isdir("/proc/self/fd"):
            self._fd = os.memfd_create("aqua-sim-clip.mp4")
            return Path(f"/proc/self/fd/{self._fd}")
        fd, name = tempfile.mkstemp(prefix=".aqua-sim-clip.", suffix=".tmp")
        os.close(fd)
        return Path(name)

    def _commit(self) -> bytes:
        try:
            with open(self._tmp, "rb") as f:
                self.data = f.read()
        finally:
            self._discard()
        return self.data

    def _discard(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        else:
            self._tmp.unlink(missing_ok=True)

    def close(self) -> bytes:  # type: ignore[override]
        """Flush the encoder and finish the MP4; returns its bytes (:attr:`data`)."""
        if self._done:
            if self.data is None:
                raise ValueError("the encoding was aborted")
            return self.data
        return super().close()


def write_video(path: str | os.PathLike, frames: Iterable[np.ndarray], *, fps: float) -> int:
    """Encode ``frames`` (uint8 RGB, all one size) to ``path``; returns the number written."""
    frames = iter(frames)
    first = next(frames, None)
    if first is None:
        raise ValueError(f"{Path(path).name}: a video needs at least one frame")
    height, width = first.shape[:2]
    with VideoWriter(path, width=width, height=height, fps=fps) as writer:
        writer.write(first)
        for rgb in frames:
            writer.write(rgb)
    return writer.num_frames


def iter_frames(path: str | os.PathLike) -> Iterator[np.ndarray]:
    """Decode every frame of ``path`` as (height, width, 3) uint8 RGB, in order."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        for frame in container.decode(stream):
            yield frame.to_ndarray(format="rgb24")


def read_frames(path: str | os.PathLike) -> np.ndarray:
    """All frames of ``path`` as one (N, height, width, 3) uint8 array."""
    frames = list(iter_frames(path))
    if not frames:
        raise ValueError(f"{path}: no video frames")
    return np.stack(frames)


def count_frames(path: str | os.PathLike, *, decode: bool = False) -> int:
    """Number of frames in ``path``: packets demuxed (fast), or frames decoded (``decode``)."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        if decode:
            return sum(1 for _ in container.decode(stream))
        return sum(1 for packet in container.demux(stream) if packet.size > 0)


def probe(path: str | os.PathLike) -> dict:
    """Codec, pixel format, size, rate and frame count as the container states them."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        return {
            "codec": stream.codec_context.name,
            "pix_fmt": stream.codec_context.pix_fmt,
            "width": stream.codec_context.width,
            "height": stream.codec_context.height,
            "fps": float(stream.average_rate) if stream.average_rate else None,
            "frames": int(stream.frames),
        }
