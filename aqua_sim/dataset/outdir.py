"""What ``OUT`` already holds, and the listings a run leaves in it.

A run claims ``OUT`` before rendering: an empty folder, the same dataset (resume), or a smaller
one that this run extends. A dataset made with messages, conditions, random conditions or
instances that are a subset of this run's is extended in place: every clip's seed and file name
depend on its own identity only, so its finished clips are exactly the ones a run of the larger
plan would make, and they are kept. Label ids are the message files' class indices whatever
subset is made (``classInd.txt`` always lists every message), so adding messages renumbers
nothing. Any other difference (seed, size, fps, layers, a changed message or condition file,
the versions that made it) is refused: those change the bytes of clips already made.

At the end, :func:`finalize` rewrites the metadata and annotation lists sorted by clip id, the
dataset card (``README.md``) and, once every planned clip is in or refused (``refused.jsonl``:
the flight or visibility check refused its seeded draws), ``SHA256SUMS``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from aqua_sim.dataset import card, files
from aqua_sim.dataset import format as fmt
from aqua_sim.dataset.format import DatasetError
from aqua_sim.dataset.plan import ClipJob
from aqua_sim.dataset.worker import paths_for
from aqua_sim.io import write_json, write_text

# Config entries a rerun may grow (each old entry kept as it was); every other one must match.
_GROWABLE = ("messages", "conditions", "random_conditions", "instances")


def extension_problems(old: dict, new: dict) -> list[str]:
    """Why a dataset made with config ``old`` cannot be resumed or extended by config ``new``
    (empty when it can); one short phrase per difference."""
    problems = [
        key
        for key in dict.fromkeys([*old, *new])
        if key not in _GROWABLE and old.get(key) != new.get(key)
    ]
    for key, what in (("messages", "message"), ("conditions", "condition")):
        before, after = old.get(key) or {}, new.get(key) or {}
        left_out = [k for k in before if k not in after]
        changed = [k for k in before if k in after and before[k] != after[k]]
        if left_out:
            problems.append(f"{key} (this run leaves out {', '.join(left_out)})")
        if changed:
            problems.append(f"{key} (the {what} file of {', '.join(changed)} changed)")
    for key in ("random_conditions", "instances"):
        if not isinstance(new.get(key), int) or new.get(key) < (old.get(key) or 0):
            problems.append(f"{key} ({old.get(key)} in OUT, {new.get(key)} now)")
    return problems


def _refuse_other_config(out_dir: Path, old, new: dict) -> None:
    """Raise unless ``new`` resumes or extends the dataset of config ``old``."""
    if old == new:
        return
    problems = extension_problems(old, new) if isinstance(old, dict) else ["(unreadable config)"]
    if problems:
        raise DatasetError(
            f"{out_dir} holds a dataset made with a different config (differs in: "
            f"{'; '.join(problems)}). A rerun may only add messages, conditions, random "
            "conditions or instances to it, with every other setting as before; pass "
            "--overwrite to delete it and start again, or choose another --out (e.g. for a "
            "smaller or differently made dataset)"
        )


def _refuse_foreign(out_dir: Path) -> None:
    others = [
        p.name for p in out_dir.iterdir() if p.name != fmt.LOCK_FILE and not p.name.endswith(".tmp")
    ]
    if others:
        raise DatasetError(
            f"{out_dir} is not empty and is not an aqua-sim dataset (no dataset.json; holds "
            f"{', '.join(sorted(others)[:5])}); choose an empty or new folder, or pass "
            "--overwrite (it removes only the generator's own files and folders)"
        )


def _remove_owned(out_dir: Path) -> None:
    for name in fmt.OWNED_ENTRIES:
        path = out_dir / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()


def claim(out_dir: Path, description: dict, overwrite: bool) -> None:
    """Make ``OUT`` this run's: refuse a foreign folder or another dataset (unless
    ``overwrite``), accept the same or a smaller one; write dataset.json and classInd.txt.

    dataset.json is written now, so an interrupted extension resumes with the same command;
    ``SHA256SUMS`` is removed until :func:`finalize` finds every planned clip in.
    """
    existing = out_dir / fmt.DATASET_JSON
    if overwrite:
        _remove_owned(out_dir)
    elif existing.exists():
        try:
            old = json.loads(existing.read_text(encoding="utf-8")).get("config")
        except (json.JSONDecodeError, AttributeError):
            old = None
        _refuse_other_config(out_dir, old, description["config"])
    else:
        _refuse_foreign(out_dir)
    files.remove_stale_temporaries(out_dir)
    (out_dir / fmt.CHECKSUMS).unlink(missing_ok=True)
    write_json(existing, description)
    labels = [c["label"] for c in description["classes"]]
    write_text(out_dir / fmt.CLASS_IND, fmt.class_index_text(labels))


def finished_records(out_dir: Path, jobs: list[ClipJob], layers: bool) -> dict[str, dict]:
    """Records of clips already complete on disk; the metadata files are rewritten to them."""
    by_id = {j.clip_id: j for j in jobs}
    done: dict[str, dict] = {}
    for split in fmt.SPLITS:
        path = out_dir / split / fmt.METADATA
        records, _ = fmt.read_records(path)
        keep = []
        for record in records:
            job = by_id.get(record["clip_id"])
            if job is None or job.split != split or record.get("file_name") != job.file_name:
                continue
            if record.get("seed") != job.seed:
                continue
            if not all(p is None or p.is_file() for p in paths_for(out_dir, job, layers)):
                continue
            keep.append(record)
            done[job.clip_id] = record
        if keep or path.exists() or any(j.split == split for j in jobs):
            fmt.write_records(path, keep)
    return done


def refusal_record(job: ClipJob, error: str) -> dict:
    """The ``refused.jsonl`` line of a clip the flight or visibility check refused."""
    return {
        "clip_id": job.clip_id,
        "file_name": job.file_name,  # the name it would have had
        "split": job.split,
        "label": job.label,
        "condition": job.condition_id,
        "seed": job.seed,
        "reason": error,
    }


def refused_records(out_dir: Path, jobs: list[ClipJob]) -> dict[str, dict]:
    """Clips of this plan that an earlier run refused (same split, name and seed: the same
    draws, so the same verdict); ``refused.jsonl`` is rewritten to them."""
    by_id = {j.clip_id: j for j in jobs}
    path = out_dir / fmt.REFUSED
    records, _ = fmt.read_records(path)
    refused = {}
    for record in records:
        job = by_id.get(record["clip_id"])
        same = job is not None and (job.split, job.file_name, job.seed) == (
            record.get("split"), record.get("file_name"), record.get("seed")
        )  # fmt: skip
        if same:
            refused[job.clip_id] = record
    if refused or path.exists():
        fmt.write_records(path, refused.values())
    return refused


def finalize(out_dir: Path, jobs: list[ClipJob], layers: bool) -> None:
    """Metadata and annotation lists, sorted by clip id, and the dataset card, written
    atomically; then, if every planned clip is in or refused, ``SHA256SUMS`` over all their
    files (so its presence means complete)."""
    refused = refused_records(out_dir, jobs)
    finished = set()
    for split in fmt.SPLITS:
        if not any(j.split == split for j in jobs):
            continue
        path = out_dir / split / fmt.METADATA
        records, _ = fmt.read_records(path)
        fmt.write_records(path, records)
        write_text(out_dir / "annotations" / f"{split}.txt", fmt.annotation_lines(split, records))
        finished.update(r["clip_id"] for r in records)
    description = json.loads((out_dir / fmt.DATASET_JSON).read_text(encoding="utf-8"))
    by_split = {s: sum(r["split"] == s for r in refused.values()) for s in fmt.SPLITS}
    write_text(out_dir / fmt.DATASET_CARD, card.dataset_card(description, by_split))
    if all(j.clip_id in finished or j.clip_id in refused for j in jobs):
        made = [j for j in jobs if j.clip_id in finished]
        paths = [p for j in made for p in paths_for(out_dir, j, layers) if p is not None]
        write_text(out_dir / fmt.CHECKSUMS, files.checksums_text(out_dir, paths))
