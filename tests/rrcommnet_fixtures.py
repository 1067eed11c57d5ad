"""A tiny dataset in the layout ``generate.py`` writes, for the RRCommNet trainer's tests.

Synthetic: a bright blob drifts across a textured background in a direction that depends on
the message (ASCEND up, DESCEND down, FOLLOW_ME to the right), so a small network learns it in
seconds on a CPU. The files, names and fields are those of the dataset issue (``dataset.json``,
``classInd.txt``, ``{split}/NN_CLASS/<clip>.mp4``, ``metadata.jsonl``,
``annotations/{split}.txt``), H.264 in MP4 via PyAV (libx264, yuv420p). While the MuJoCo
generator (``aqua_sim.dataset.generate_dataset``) cannot render yet, this stands in for it.
"""

from __future__ import annotations

import json
from pathlib import Path

import av
import numpy as np

TINY_CLASSES = ("ASCEND", "DESCEND", "FOLLOW_ME")
_DIRECTIONS = {"ASCEND": (0.0, -1.0), "DESCEND": (0.0, 1.0), "FOLLOW_ME": (1.0, 0.0)}  # (dx, dy)


def _background(rng, width: int, height: int, tint) -> np.ndarray:
    """Blocky noise texture (a stand-in for sand, tiles, rock), tinted like the water."""
    coarse = rng.random((height // 8 + 1, width // 8 + 1))
    texture = np.kron(coarse, np.ones((8, 8)))[:height, :width]
    return (40 + 60 * texture[..., None] * np.asarray(tint)[None, None, :]).astype(np.float32)


def _clip_frames(
    label: str, rng, *, width: int, height: int, frames: int, tint, speed_px
) -> np.ndarray:
    background = _background(rng, width, height, tint)
    dx, dy = _DIRECTIONS[label]
    speed_px = rng.uniform(*speed_px)
    travel = speed_px * (frames - 1)
    # Start so that the whole path stays in the frame.
    x0 = width / 2 - dx * travel / 2 + rng.uniform(-4, 4)
    y0 = height / 2 - dy * travel / 2 + rng.uniform(-4, 4)
    yy, xx = np.mgrid[0:height, 0:width]
    out = np.empty((frames, height, width, 3), dtype=np.uint8)
    for t in range(frames):
        cx, cy = x0 + dx * speed_px * t, y0 + dy * speed_px * t
        blob = np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * 3.5**2))
        frame = background + 190 * blob[..., None]
        out[t] = np.clip(frame, 0, 255).astype(np.uint8)
    return out


def write_mp4(path: Path, frames: np.ndarray, *, fps: int = 30) -> None:
    """H.264 MP4 of uint8 RGB frames [n, h, w, 3] (even sizes)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.width, stream.height, stream.pix_fmt = frames.shape[2], frames.shape[1], "yuv420p"
        stream.options = {"crf": "12", "preset": "veryfast"}
        for frame in frames:
            container.mux(stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")))
        container.mux(stream.encode())


def write_tiny_dataset(
    out: Path,
    *,
    classes=TINY_CLASSES,
    train_conditions=("pool_a", "lake_b"),
    test_conditions=("ocean_c",),
    instances: int = 2,
    frames: int = 24,
    width: int = 96,
    height: int = 80,
    fps: int = 30,
    seed: int = 0,
    speed_px=(2.0, 2.4),
) -> Path:
    """Write the dataset into ``out`` and return it; same arguments give the same files."""
    out = Path(out)
    tints = {
        c: np.random.default_rng([seed, i]).uniform(0.5, 1.0, 3)
        for i, c in enumerate((*train_conditions, *test_conditions))
    }
    records = {"train": [], "test": []}
    for split, conditions in (("train", train_conditions), ("test", test_conditions)):
        for condition in conditions:
            for label_id, label in enumerate(classes):
                for k in range(instances):
                    clip_id = f"{label}__{condition}__{k:02d}"
                    file_name = f"{label_id + 1:02d}_{label}/{clip_id}.mp4"
                    rng = np.random.default_rng([seed, label_id, k, sorted(tints).index(condition)])
                    clip = _clip_frames(
                        label,
                        rng,
                        width=width,
                        height=height,
                        frames=frames,
                        tint=tints[condition],
                        speed_px=speed_px,
                    )
                    write_mp4(out / split / file_name, clip, fps=fps)
                    records[split].append(
                        {
                            "clip_id": clip_id,
                            "file_name": file_name,
                            "label": label,
                            "label_id": label_id,
                            "condition": condition,
                            "seed": int(rng.integers(2**31)),
                            "duration_s": frames / fps,
                            "frames": frames,
                            "width": width,
                            "height": height,
                        }
                    )
    for split, rows in records.items():
        (out / split / "metadata.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
        (out / "annotations").mkdir(parents=True, exist_ok=True)
        (out / "annotations" / f"{split}.txt").write_text(
            "".join(f"{split}/{r['file_name']} {r['label_id']}\n" for r in rows)
        )
    (out / "classInd.txt").write_text("".join(f"{i} {c}\n" for i, c in enumerate(classes, 1)))
    description = {
        "name": "tiny synthetic test dataset",
        "classes": [{"index": i + 1, "label_id": i, "label": c} for i, c in enumerate(classes)],
        "num_classes": len(classes),
        "fps": fps,
        "width": width,
        "height": height,
        "codec": {"container": "mp4", "codec": "h264", "encoder": "libx264"},
        "seed": seed,
        "splits": {
            "train": {"conditions": list(train_conditions)},
            "test": {"conditions": list(test_conditions)},
        },
    }
    (out / "dataset.json").write_text(json.dumps(description, indent=2) + "\n")
    return out
