"""A training view of several generated datasets: links to their clips, no copies.

    python tools/join_view.py OUT data-4x@0 data-colour

``SRC@K,L`` takes only instances K, L of SRC's split. The first source's clips keep their
names; the others' file names, clip ids and condition ids get the source folder's name as a
prefix (``data-colour__``), since two datasets reuse ids such as ``random_000`` for different
waters. ``dataset.json`` and ``classInd.txt`` come from the first source, and every source must
have the same classes. Only ``--split`` (default train) is in the view.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def parse_source(text: str) -> tuple[Path, set[int] | None]:
    folder, _, instances = text.partition("@")
    return Path(folder), ({int(k) for k in instances.split(",")} if instances else None)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("out", type=Path, help="view folder to create (must not exist)")
    p.add_argument("sources", nargs="+", help="dataset folders, SRC or SRC@K,L (instances)")
    p.add_argument("--split", default="train", choices=("train", "test"))
    args = p.parse_args(argv)
    if args.out.exists():
        sys.exit(f"join_view: {args.out} exists; choose a new folder")
    sources = [parse_source(s) for s in args.sources]
    classes = (sources[0][0] / "classInd.txt").read_text()
    for folder, _ in sources:
        if (folder / "classInd.txt").read_text() != classes:
            sys.exit(f"join_view: {folder}/classInd.txt differs from {sources[0][0]}'s")

    split_dir = args.out / args.split
    split_dir.mkdir(parents=True)
    (args.out / "annotations").mkdir()
    for name in ("dataset.json", "classInd.txt"):
        (args.out / name).write_bytes((sources[0][0] / name).read_bytes())
    records, annotations = [], []
    for i, (folder, instances) in enumerate(sources):
        prefix = "" if i == 0 else f"{folder.name}__"
        before = len(records)
        for line in (folder / args.split / "metadata.jsonl").read_text().splitlines():
            r = json.loads(line)
            if instances is not None and r["instance"] not in instances:
                continue
            class_dir, clip = r["file_name"].split("/")
            target = (folder / args.split / r["file_name"]).resolve()
            (split_dir / class_dir).mkdir(exist_ok=True)
            link = split_dir / class_dir / f"{prefix}{clip}"
            link.symlink_to(os.path.relpath(target, link.parent))
            r.update(
                file_name=f"{class_dir}/{prefix}{clip}",
                clip_id=prefix + r["clip_id"],
                condition=prefix + r["condition"],
                ground_truth=os.path.relpath(
                    (folder / args.split / r["ground_truth"]).resolve(), split_dir.resolve()
                ),
            )
            records.append(r)
            annotations.append(f"{args.split}/{r['file_name']} {r['label_id']}")
        print(f"{folder}: {len(records) - before} {args.split} clips")
    text = "".join(json.dumps(r) + "\n" for r in records)
    (split_dir / "metadata.jsonl").write_text(text)
    (args.out / "annotations" / f"{args.split}.txt").write_text("\n".join(annotations) + "\n")
    print(f"{args.out}: {len(records)} {args.split} clips")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
