"""Builds the README picture: one message in several water conditions, from a generated dataset.

    .venv/bin/python tools/make_figure.py --data data --out docs/u_turn_conditions.jpg

Each tile is the frame at --at (fraction of the clip) of the first instance of the message in
one condition; conditions are taken in file order, two per family when available.
"""

import argparse
import json
from pathlib import Path

import cv2
import numpy as np

from aqua_sim.dataset import video


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--message", default="U_TURN")
    parser.add_argument("--at", type=float, default=0.45, help="fraction of the clip (0-1)")
    parser.add_argument("--per-family", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("docs/u_turn_conditions.jpg"))
    args = parser.parse_args()

    records = []
    for split in ("train", "test"):
        for line in (args.data / split / "metadata.jsonl").read_text().splitlines():
            record = json.loads(line)
            if record["label"] == args.message:
                records.append((split, record))
    if not records:
        raise SystemExit(f"no clip of {args.message} in {args.data}")
    chosen, count = [], {}
    for split, record in sorted(records, key=lambda r: r[1]["condition"]):
        family = record["family"]
        if count.get(family, 0) < args.per_family:
            count[family] = count.get(family, 0) + 1
            chosen.append((split, record))
    tiles = []
    for split, record in chosen:
        frames = video.read_frames(args.data / split / record["file_name"])
        tile = frames[int(args.at * (len(frames) - 1))].copy()
        label = f"{record['condition']} ({split})"
        cv2.putText(
            tile, label, (5, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA
        )
        tiles.append(tile)
    columns = 4
    while len(tiles) % columns:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i : i + columns]) for i in range(0, len(tiles), columns)]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(
        str(args.out),
        cv2.cvtColor(np.vstack(rows), cv2.COLOR_RGB2BGR),
        [cv2.IMWRITE_JPEG_QUALITY, 88],
    )
    print(f"{args.out}: {len(chosen)} conditions")


if __name__ == "__main__":
    main()
