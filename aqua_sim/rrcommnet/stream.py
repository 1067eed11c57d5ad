"""Streaming recognition: the model slid over a video of any length, and a transcript of it.

Frames are decoded one at a time (at the model's working size) into a buffer of the last
``window_s`` seconds; every ``hop_s`` seconds the buffer is scored as one clip (the frames of
the model's input taken from it as at test time: spread over the window for a whole-clip model,
consecutive windows averaged otherwise), in 1, 5 or 10 crops. The window's message is the most
probable one, or none when its probability is below ``threshold``.

``transcribe`` merges consecutive windows of one message into one transcribed message. Each
window speaks for the ``hop_s`` around its centre, so a message runs from the centre of its
first window less half a hop to the centre of its last plus half a hop. A run of fewer than
``min_windows`` windows is dropped as a flicker. A message is *emitted* (known to a listener
following the stream live) when its ``min_windows``-th window has been scored: that window's
end in video time plus the time its scoring took.
"""

from __future__ import annotations

import collections
import dataclasses
import time
from collections.abc import Iterator
from pathlib import Path

import av
import numpy as np
import torch
from av.video.reformatter import VideoReformatter

from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import runtime

STREAM_CROPS = (1, 5, 10)
NONE_LABEL = "none"


@dataclasses.dataclass(frozen=True)
class WindowScore:
    """One scored window: its span in video time, message probabilities, scoring time."""

    start_s: float
    end_s: float
    probabilities: tuple[float, ...]
    compute_s: float


@dataclasses.dataclass(frozen=True)
class TranscribedMessage:
    label: str
    start_s: float
    end_s: float
    confidence: float  # mean probability of the message over its windows
    emitted_s: float  # video time at which a live listener would know it
    windows: int

    def to_dict(self) -> dict:
        return {
            "label": self.label,
            "segment": [round(self.start_s, 3), round(self.end_s, 3)],
            "confidence": round(self.confidence, 4),
            "emitted_s": round(self.emitted_s, 3),
            "windows": self.windows,
        }


@dataclasses.dataclass(frozen=True)
class StreamResult:
    windows: list[WindowScore]
    fps: float
    frames: int
    wall_s: float  # decoding and scoring, the whole stream

    @property
    def duration_s(self) -> float:
        return self.frames / self.fps if self.fps else 0.0

    @property
    def real_time_factor(self) -> float:
        """Seconds of video per second of work: 1 or more keeps up with a live camera."""
        return self.duration_s / self.wall_s if self.wall_s > 0 else float("inf")


def check_stream_settings(
    *, window_s: float, hop_s: float, threshold: float, crops: int, min_windows: int
) -> None:
    """Refuse settings the stream cannot run with; messages name the flags."""
    if not window_s > 0:
        raise ValueError(f"--window must be a positive number of seconds, got {window_s}")
    if not 0 < hop_s <= window_s:
        raise ValueError(f"--hop must be positive and at most --window ({window_s} s), got {hop_s}")
    if not 0.0 <= threshold <= 1.0:
        raise ValueError(f"--threshold must lie in [0, 1], got {threshold}")
    if crops not in STREAM_CROPS:
        raise ValueError(f"--window-crops must be one of {STREAM_CROPS}, got {crops}")
    if min_windows < 1:
        raise ValueError(f"--min-windows must be at least 1, got {min_windows}")


def iter_frames(path: Path, *, crop_px: int) -> Iterator[tuple[float, np.ndarray]]:
    """(frame rate, frame) for every frame of a video, uint8 ``[h, w, 3]`` at working size."""
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise rdata.VideoDecodeError(f"{path} has no video stream")
            stream = container.streams.video[0]
            fps = float(stream.average_rate or stream.guessed_rate or 0.0)
            if fps <= 0:
                raise rdata.VideoDecodeError(f"{path}: no frame rate in the video stream")
            scaler, size = VideoReformatter(), None
            for frame in container.decode(stream):
                if size is None:
                    size = rdata.working_size(frame.width, frame.height, crop_px)
                rgb = scaler.reformat(
                    frame, width=size[0], height=size[1], format="rgb24", interpolation="AREA"
                )
                yield fps, rgb.to_ndarray()
    except av.FFmpegError as exc:
        raise rdata.VideoDecodeError(f"cannot decode {path}: {exc}") from exc


@torch.no_grad()
def score_window(model, frames: torch.Tensor, *, classes, crops: int, device) -> torch.Tensor:
    """Message probabilities of one window (uint8 ``[n, h, w, 3]``), as ``predict`` scores a
    clip, in 1 (centre), 5 or 10 crops."""
    from aqua_sim.rrcommnet import evaluate as reval

    if crops != 1:
        probs, _, _ = reval.predict_frames(
            model, frames, classes=classes, device=device, crops=crops
        )
        return probs
    config = model.config
    transform = rdata.CenterCropTransform(crop_px=config.crop_px, input_norm=config.input_norm)
    chunks = rdata.model_test_chunks(len(frames), config)
    batch = torch.stack([transform(frames[torch.from_numpy(i)]) for i in chunks]).to(device)
    return torch.softmax(model(batch).float().mean(0), dim=0).cpu()


def stream_video(
    model,
    path: str | Path,
    *,
    classes,
    window_s: float,
    hop_s: float,
    crops: int = 1,
    device=None,
    progress=None,
) -> StreamResult:
    """Score every ``hop_s`` the last ``window_s`` seconds of ``path`` (and once more at its
    end if frames came after the last window); a video shorter than a window is one window.
    ``progress(seconds_of_video)`` is called after each window."""
    device = device or torch.device("cpu")
    model.eval()
    t0 = time.perf_counter()
    windows: list[WindowScore] = []
    buffer: collections.deque = collections.deque()
    fps, count, window_frames, hop_frames, since_last = 0.0, 0, 0, 0, 0

    def score() -> None:
        started = time.perf_counter()
        frames = torch.from_numpy(np.stack(buffer))
        probs = score_window(model, frames, classes=classes, crops=crops, device=device)
        windows.append(
            WindowScore(
                (count - len(buffer)) / fps,
                count / fps,
                tuple(probs.tolist()),
                time.perf_counter() - started,
            )
        )
        if progress is not None:
            progress(count / fps)

    for rate, frame in iter_frames(Path(path), crop_px=model.config.crop_px):
        if not window_frames:
            fps = rate
            window_frames = max(1, round(window_s * fps))
            hop_frames = max(1, round(hop_s * fps))
            buffer = collections.deque(maxlen=window_frames)
        buffer.append(frame)
        count += 1
        since_last += 1
        if len(buffer) == window_frames and (not windows or since_last >= hop_frames):
            score()
            since_last = 0
    if count and (not windows or since_last):
        score()
    if not count:
        raise rdata.VideoDecodeError(f"{path} holds no decodable frame")
    return StreamResult(windows, fps, count, time.perf_counter() - t0)


def transcribe(
    windows: list[WindowScore],
    classes,
    *,
    threshold: float,
    min_windows: int,
    hop_s: float,
    duration_s: float | None = None,
) -> list[TranscribedMessage]:
    """Merge consecutive windows of one message into messages (module docstring)."""
    labels = []
    for w in windows:
        best = int(np.argmax(w.probabilities))
        labels.append(classes[best] if w.probabilities[best] >= threshold else None)
    messages, start = [], 0
    while start < len(windows):
        stop = start
        while stop + 1 < len(windows) and labels[stop + 1] == labels[start]:
            stop += 1
        run = windows[start : stop + 1]
        if labels[start] is not None and len(run) >= min_windows:
            index = classes.index(labels[start])
            centre = [(w.start_s + w.end_s) / 2 for w in run]
            end = centre[-1] + hop_s / 2
            deciding = run[min_windows - 1]
            messages.append(
                TranscribedMessage(
                    label=labels[start],
                    start_s=max(0.0, centre[0] - hop_s / 2),
                    end_s=end if duration_s is None else min(duration_s, end),
                    confidence=float(np.mean([w.probabilities[index] for w in run])),
                    emitted_s=deciding.end_s + deciding.compute_s,
                    windows=len(run),
                )
            )
        start = stop + 1
    return messages


def transcript_text(messages: list[TranscribedMessage]) -> str:
    """One line per message: ``  12.30 -  16.80 s  YES  0.912``."""
    if not messages:
        return f"(no message above the threshold: {NONE_LABEL})\n"
    return "".join(
        f"{m.start_s:7.2f} - {m.end_s:7.2f} s  {m.label:<22} {m.confidence:.3f}\n" for m in messages
    )


def prepare(model, device) -> torch.nn.Module:
    """A torch model on ``device`` in the layout predict uses; an ONNX recognizer unchanged."""
    if isinstance(model, torch.nn.Module):
        return runtime.prepare_model(model, device, channels_last=device.type == "cpu")
    return model
