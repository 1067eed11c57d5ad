"""The MP4 writer and readers: frame-exact round trips, deterministic bytes, atomic files."""

import cv2
import numpy as np
import pytest

from aqua_sim.dataset import video


def _frames(n=23, h=48, w=64, seed=0):
    """Smooth moving gradients plus a little noise: like rendered frames, unlike pure noise."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w]
    out = []
    for i in range(n):
        r = (x * 4 + i * 3) % 256
        g = (y * 5 + i * 2) % 256
        b = ((x + y) * 2 + i) % 256
        frame = np.stack([r, g, b], -1) + rng.normal(0, 2, (h, w, 3))
        top, left = (i * 7) % (h - 12), (i * 11) % (w - 12)
        frame[top : top + 12, left : left + 12] = 255  # a marker that moves: frames differ
        out.append(np.clip(frame, 0, 255).astype(np.uint8))
    return out


def test_round_trip_counts_and_pixels(tmp_path):
    frames = _frames()
    path = tmp_path / "clip.mp4"
    assert video.write_video(path, frames, fps=30) == len(frames)
    decoded = video.read_frames(path)
    assert decoded.shape == (len(frames), 48, 64, 3) and decoded.dtype == np.uint8
    assert video.count_frames(path) == len(frames)
    assert video.count_frames(path, decode=True) == len(frames)
    info = video.probe(path)
    assert info == {
        "codec": "h264",
        "pix_fmt": "yuv420p",
        "width": 64,
        "height": 48,
        "fps": 30.0,
        "frames": len(frames),
    }
    # Lossy, but each decoded frame is closest to the frame written at its index: none is
    # dropped, duplicated or reordered.
    written = np.stack(frames).astype(np.int16)
    for i, frame in enumerate(decoded.astype(np.int16)):
        error = np.abs(written - frame).mean(axis=(1, 2, 3))
        assert int(np.argmin(error)) == i and error[i] < 10.0


def test_opencv_reads_the_same_number_of_frames(tmp_path):
    path = tmp_path / "clip.mp4"
    video.write_video(path, _frames(17), fps=25)
    capture = cv2.VideoCapture(str(path))
    count = 0
    while capture.read()[0]:
        count += 1
    capture.release()
    assert count == 17


def test_bytes_depend_only_on_frames(tmp_path):
    frames = _frames()
    a, b = tmp_path / "a.mp4", tmp_path / "b.mp4"
    video.write_video(a, frames, fps=30)
    video.write_video(b, frames, fps=30)
    assert a.read_bytes() == b.read_bytes()
    frames[5] = frames[5] // 2
    video.write_video(b, frames, fps=30)
    assert a.read_bytes() != b.read_bytes()


def test_index_at_the_front_for_streaming(tmp_path):
    path = tmp_path / "clip.mp4"
    video.write_video(path, _frames(5), fps=30)
    head = path.read_bytes()[:64]
    assert head[4:8] == b"ftyp" and b"moov" in head  # +faststart: browsers play while loading


def test_the_in_memory_encoder_gives_the_bytes_of_the_file_writer(tmp_path):
    frames = _frames(7)
    video.write_video(tmp_path / "a.mp4", frames, fps=30)
    with video.VideoEncoder(width=64, height=48, fps=30) as encoder:
        for frame in frames:
            encoder.write(frame)
    assert encoder.data == (tmp_path / "a.mp4").read_bytes()
    assert encoder.close() is encoder.data
    with pytest.raises(RuntimeError), video.VideoEncoder(width=64, height=48, fps=30) as aborted:
        aborted.write(frames[0])
        raise RuntimeError("simulated crash")
    assert aborted.data is None and list(tmp_path.iterdir()) == [tmp_path / "a.mp4"]


def test_an_aborted_write_leaves_nothing(tmp_path):
    path = tmp_path / "clip.mp4"
    with pytest.raises(RuntimeError):
        with video.VideoWriter(path, width=64, height=48, fps=30) as writer:
            for frame in _frames(4):
                writer.write(frame)
            assert not path.exists()  # nothing under the final name while writing
            raise RuntimeError("simulated crash")
    assert list(tmp_path.iterdir()) == []


def test_an_existing_video_survives_a_failed_rewrite(tmp_path):
    path = tmp_path / "clip.mp4"
    video.write_video(path, _frames(6), fps=30)
    before = path.read_bytes()
    with pytest.raises(ValueError):
        with video.VideoWriter(path, width=64, height=48, fps=30) as writer:
            writer.write(np.zeros((10, 10, 3), np.uint8))  # wrong size
    assert path.read_bytes() == before


@pytest.mark.parametrize("size", [(63, 48), (64, 47), (0, 48)])
def test_odd_or_empty_sizes_are_refused(tmp_path, size):
    with pytest.raises(ValueError, match="even"):
        video.VideoWriter(tmp_path / "x.mp4", width=size[0], height=size[1], fps=30)


def test_non_integer_rates(tmp_path):
    assert video.frame_rate(29.97) == video.Fraction(30000, 1001)
    path = tmp_path / "clip.mp4"
    video.write_video(path, _frames(9), fps=29.97)
    assert video.count_frames(path, decode=True) == 9
    assert abs(video.probe(path)["fps"] - 29.97) < 1e-3
    for bad in (0.0, -1.0, float("nan"), 1000.0):
        with pytest.raises(ValueError):
            video.frame_rate(bad)


def test_empty_video_is_refused(tmp_path):
    with pytest.raises(ValueError, match="at least one frame"):
        video.write_video(tmp_path / "x.mp4", [], fps=30)
    assert list(tmp_path.iterdir()) == []


_ENCODE_WITH_DIRTY_HEAP = """
import ctypes, sys
import numpy as np
from aqua_sim.dataset import video
libc = ctypes.CDLL("libc.so.6")
libc.malloc.restype = ctypes.c_void_p
blocks = []
for n in (16, 64, 256, 1024, 3072, 4096, 20480, 65536) * 50:
    p = libc.malloc(n)
    ctypes.memset(p, int(sys.argv[2]), n)
    blocks.append(p)
for p in blocks:
    libc.free(ctypes.c_void_p(p))
video.write_video(sys.argv[1], list(np.load(sys.argv[3])), fps=15)
"""


def test_bytes_do_not_depend_on_the_process(tmp_path):
    """Same frames, two processes whose free memory holds different garbage: same file.

    (x264's macroblock tree read uninitialised memory, so short clips re-rendered by another
    worker differed; this is the regression test.)
    """
    import subprocess
    import sys

    frames = tmp_path / "frames.npy"
    np.save(frames, np.stack(_frames(9, 48, 64)))
    outputs = []
    for fill in (0, 255):
        out = tmp_path / f"clip_{fill}.mp4"
        subprocess.run(
            [sys.executable, "-c", _ENCODE_WITH_DIRTY_HEAP, str(out), str(fill), str(frames)],
            check=True,
        )
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1]
