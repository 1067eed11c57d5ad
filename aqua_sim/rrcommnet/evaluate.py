"""The paper's test protocol and metrics: whole clips, 10 crops per window, averaged scores.

Each clip is cut into consecutive windows of the model's length (``data.test_chunks``; a model
trained with ``temporal_sampling="whole"`` takes one input spread over the clip, or
``phases`` of them at staggered frames of each segment); each
window is scored in 10 crops (four corners, centre, and the same flipped; 5 without the mirror
images on request, for a model trained without mirrored views of most messages); scores are averaged
over crops and windows, then a softmax gives the message probabilities. Flipped crops credit
the mirror partner of a left/right message pair (``data.mirror_permutation``; the identity when
the class list has no such pairs).

Metrics, per message and overall, as in Enan et al.: recognition accuracy, recognition
probability (mean softmax probability of the true message) and inference time per clip (wall
time of the 10-crop protocol on decoded frames: crops, forward passes, averaging; decoding is
excluded); plus top-3 accuracy and the confusion matrix (JSON and PNG). ``table_iii`` lays the
figures out like the paper's Table III, one row per message.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from aqua_sim.io import atomic_open, write_text
from aqua_sim.rrcommnet import data as rdata
from aqua_sim.rrcommnet import runtime
from aqua_sim.rrcommnet.model import RRCommNet


@dataclasses.dataclass(frozen=True)
class ClipPrediction:
    rel_path: str
    label_id: int
    probabilities: tuple[float, ...]
    inference_time_s: float
    windows: int
    condition: str = ""  # the water the clip was rendered in (metadata.jsonl)

    @property
    def predicted(self) -> int:
        return int(np.argmax(self.probabilities))


@torch.no_grad()
def predict_frames(
    model: RRCommNet,
    frames: torch.Tensor,
    *,
    classes,
    device=None,
    amp_dtype=None,
    phases: int = 1,
    crops: int = 10,
) -> tuple[torch.Tensor, float, int]:
    """Message probabilities of one decoded clip (uint8 ``[n, h, w, 3]`` at working size).

    ``phases``: inputs per clip of a whole-clip model (``data.test_chunks``); ``crops``: 10
    (the paper's) or 5 (no mirror images, ``data.TEST_CROPS``).
    Returns (probabilities [num_classes], inference time in s, number of windows).
    """
    device = device or torch.device("cpu")
    config = model.config
    transform = rdata.TenCropTransform(
        crop_px=config.crop_px, input_norm=config.input_norm, crops=crops
    )
    perm = torch.tensor(rdata.mirror_permutation(classes), device=device)
    model.eval()
    t0 = time.perf_counter()
    windows = rdata.model_test_chunks(len(frames), config, phases=phases)
    total = torch.zeros(config.num_classes, device=device)
    for indices in windows:
        batch = transform(frames[torch.from_numpy(indices)]).to(device)  # [crops, T, 3, s, s]
        with runtime.autocast(device, amp_dtype):
            scores = model(batch).float()
        scores = torch.cat([scores[:5], scores[5:][:, perm]])  # no-op for 5 crops
        total += scores.mean(0)
    probabilities = torch.softmax(total / len(windows), dim=0).cpu()
    return probabilities, time.perf_counter() - t0, len(windows)


def evaluate_records(
    models: Sequence[RRCommNet],
    records,
    *,
    classes,
    device=None,
    amp_dtype=None,
    workers: int = 0,
    progress: bool = True,
    phases: int = 1,
    crops: int = 10,
) -> list[list[ClipPrediction]]:
    """Run the protocol over ``records`` for each of ``models`` (one list of predictions per
    model, in the order given). Each clip is decoded once for all models of the same crop
    size, not once per model. ``workers=0`` decodes in this process, so the inference times
    are not disturbed by decoding running beside them."""
    from tqdm import tqdm

    models = list(models)
    predictions: list[list[ClipPrediction]] = [[] for _ in models]
    for crop_px in sorted({m.config.crop_px for m in models}):
        group = [i for i, m in enumerate(models) if m.config.crop_px == crop_px]
        loader = DataLoader(
            rdata.WholeClips(records, crop_px=crop_px),
            batch_size=None,
            num_workers=workers,
            worker_init_fn=rdata.worker_init,
            generator=rdata.loader_generator(),
        )
        desc = "evaluate" if len(group) == 1 else f"evaluate {len(group)} models"
        for frames, label, index in tqdm(loader, desc=desc, unit="clip", disable=not progress):
            record = records[index]
            for i in group:
                probs, seconds, windows = predict_frames(
                    models[i],
                    frames,
                    classes=classes,
                    device=device,
                    amp_dtype=amp_dtype,
                    phases=phases,
                    crops=crops,
                )
                predictions[i].append(
                    ClipPrediction(
                        record.rel_path,
                        int(label),
                        tuple(probs.tolist()),
                        seconds,
                        windows,
                        record.condition,
                    )
                )
    return predictions


def ensemble(members: list[list[ClipPrediction]]) -> list[ClipPrediction]:
    """Each clip's message probabilities averaged over models scored on the same clips (an
    ensemble of independently trained models); its inference time and windows are the sums."""
    if len(members) < 2:
        raise ValueError(f"an ensemble needs at least 2 models, got {len(members)}")
    first = members[0]
    for other in members[1:]:
        if [(p.rel_path, p.label_id) for p in other] != [(p.rel_path, p.label_id) for p in first]:
            raise ValueError("ensemble members were scored on different clips")
    combined = []
    for i, clip in enumerate(first):
        scored = [m[i] for m in members]
        combined.append(
            dataclasses.replace(
                clip,
                probabilities=tuple(np.mean([p.probabilities for p in scored], axis=0).tolist()),
                inference_time_s=sum(p.inference_time_s for p in scored),
                windows=sum(p.windows for p in scored),
            )
        )
    return combined


def summarize(predictions: list[ClipPrediction], classes) -> dict:
    """Per-message and overall metrics plus the confusion matrix (rows true, columns predicted)."""
    n = len(classes)
    matrix = np.zeros((n, n), dtype=int)
    for p in predictions:
        matrix[p.label_id, p.predicted] += 1

    def stats(subset: list[ClipPrediction]) -> dict:
        if not subset:
            return {
                "clips": 0,
                "accuracy": None,
                "recognition_probability": None,
                "top3_accuracy": None,
                "inference_time_s": None,
            }
        top3 = [p.label_id in np.argsort(p.probabilities)[::-1][:3] for p in subset]
        return {
            "clips": len(subset),
            "accuracy": float(np.mean([p.predicted == p.label_id for p in subset])),
            "recognition_probability": float(
                np.mean([p.probabilities[p.label_id] for p in subset])
            ),
            "top3_accuracy": float(np.mean(top3)),
            "inference_time_s": float(np.mean([p.inference_time_s for p in subset])),
        }

    per_message = {
        name: stats([p for p in predictions if p.label_id == i]) for i, name in enumerate(classes)
    }
    per_condition = {}
    for condition in sorted({p.condition for p in predictions}):
        subset = [p for p in predictions if p.condition == condition]
        counts = np.bincount([p.predicted for p in subset], minlength=n)
        top = int(np.argmax(counts))
        # The most frequent answer shows a model that answers the water, not the robot.
        per_condition[condition] = stats(subset) | {
            "most_predicted": classes[top],
            "most_predicted_clips": int(counts[top]),
        }
    return {
        "classes": list(classes),
        "overall": stats(predictions),
        "per_message": per_message,
        "per_condition": per_condition,
        "confusion_matrix": matrix.tolist(),
        "clips": [dataclasses.asdict(p) | {"predicted": p.predicted} for p in predictions],
    }


def _fmt(value, scale=1.0, digits=2) -> str:
    return "-" if value is None else f"{value * scale:.{digits}f}"


def table_iii(results: dict[str, dict]) -> str:
    """Markdown table like the paper's Table III: per message, accuracy (%), recognition
    probability and inference time (s) for each model in ``results`` (name -> summary)."""
    names = list(results)
    classes = results[names[0]]["classes"]
    header = ["Message"]
    for name in names:
        header += [f"{name} accuracy (%)", f"{name} probability", f"{name} time (s)"]
    lines = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join([":---"] + ["---:"] * (len(header) - 1)) + "|",
    ]
    rows = [(c, [results[m]["per_message"][c] for m in names]) for c in classes]
    rows.append(("**Overall**", [results[m]["overall"] for m in names]))
    for label, cells in rows:
        values = [label]
        for s in cells:
            values += [
                _fmt(s["accuracy"], 100),
                _fmt(s["recognition_probability"], 1, 3),
                _fmt(s["inference_time_s"], 1, 3),
            ]
        lines.append("| " + " | ".join(values) + " |")
    return "\n".join(lines) + "\n"


def condition_table(summary: dict) -> str:
    """Markdown table of one model per water: accuracy, probability, its most frequent answer,
    and what the water is (``summary["waters"]``, from ``data.water_summary``, when given)."""
    waters = summary.get("waters") or {}
    lines = [
        "| condition | clips | accuracy (%) | probability | most frequent prediction | water |",
        "|:---|---:|---:|---:|:---|:---|",
    ]
    for condition, s in summary["per_condition"].items():
        lines.append(
            f"| {condition or '-'} | {s['clips']} | {_fmt(s['accuracy'], 100)} | "
            f"{_fmt(s['recognition_probability'], 1, 3)} | "
            f"{s['most_predicted']} ({s['most_predicted_clips']} of {s['clips']}) | "
            f"{waters.get(condition) or '-'} |"
        )
    return "\n".join(lines) + "\n"


def error_table(summary: dict) -> str:
    """Markdown list of the misclassified clips, by water: the true message, the answer, and
    the probabilities of both, so the errors left can be looked up and watched."""
    classes = summary["classes"]
    lines = [
        "| clip | condition | true message | predicted | p(true) | p(predicted) |",
        "|:---|:---|:---|:---|---:|---:|",
    ]
    wrong = [c for c in summary["clips"] if c["predicted"] != c["label_id"]]
    for c in sorted(wrong, key=lambda c: (c["condition"], c["rel_path"])):
        probs = c["probabilities"]
        lines.append(
            f"| {c['rel_path']} | {c['condition'] or '-'} | {classes[c['label_id']]} | "
            f"{classes[c['predicted']]} | {probs[c['label_id']]:.3f} | "
            f"{probs[c['predicted']]:.3f} |"
        )
    total = len(summary["clips"])
    return "\n".join(lines) + f"\n\n{len(wrong)} of {total} clips misclassified.\n"


def save_confusion_png(matrix, classes, path: Path, *, title: str) -> None:
    """Row-normalised confusion matrix with counts, true message down, predicted across."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts = np.asarray(matrix)
    rows = counts.sum(1, keepdims=True)
    share = np.divide(counts, rows, out=np.zeros_like(counts, dtype=float), where=rows > 0)
    size = 2.0 + 0.45 * len(classes)
    fig, ax = plt.subplots(figsize=(size + 1.5, size))
    image = ax.imshow(share, cmap="Blues", vmin=0.0, vmax=1.0)
    ax.set_xticks(range(len(classes)), classes, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(classes)), classes, fontsize=8)
    ax.set_xlabel("predicted message")
    ax.set_ylabel("true message")
    ax.set_title(title, fontsize=10)
    for i in range(len(classes)):
        for j in range(len(classes)):
            if counts[i, j]:
                ax.text(
                    j,
                    i,
                    str(counts[i, j]),
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="white" if share[i, j] > 0.5 else "black",
                )
    fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="share of the true message's clips")
    fig.tight_layout()
    with atomic_open(path, "wb") as f:
        fig.savefig(f, dpi=120, format="png")
    plt.close(fig)


def write_report(summary: dict, out: Path, *, name: str) -> None:
    """``metrics.json``, ``confusion.json``, ``confusion.png``, ``conditions.md`` (per water) and
    ``errors.md`` (the misclassified clips) of one model under ``out``; each file appears whole
    or not at all."""
    write_text(out / "metrics.json", json.dumps(summary, indent=2) + "\n")
    write_text(out / "conditions.md", condition_table(summary))
    write_text(out / "errors.md", error_table(summary))
    write_text(
        out / "confusion.json",
        json.dumps(
            {
                "classes": summary["classes"],
                "rows": "true message",
                "columns": "predicted message",
                "matrix": summary["confusion_matrix"],
            },
            indent=2,
        )
        + "\n",
    )
    acc = summary["overall"]["accuracy"]
    save_confusion_png(
        summary["confusion_matrix"],
        summary["classes"],
        out / "confusion.png",
        title=f"{name}: accuracy {_fmt(acc, 100, 1)}% on {summary['overall']['clips']} clips",
    )


def write_index(results: dict[str, dict], out: Path) -> str:
    """``table.md`` (Table III layout) and ``summary.json`` (overall figures, checkpoint, phases
    and crops per model) for the models in ``results`` (name -> summary); returns the table."""
    table = table_iii(results)
    write_text(out / "table.md", table)
    fields = ("overall", "checkpoint", "phases", "crops")
    index = {name: {f: r.get(f) for f in fields} for name, r in results.items()}
    write_text(out / "summary.json", json.dumps(index, indent=2) + "\n")
    return table


# ---------------------------------------------------------------------------------------------
# Ensembles of saved reports: the per-clip probabilities in metrics.json are all an ensemble
# needs, so earlier evaluations combine in seconds instead of re-running every model.

REPORT_FIELDS = ("classes", "overall", "per_message", "clips")


def read_report(path: str | Path) -> dict:
    """A model's ``metrics.json`` as ``write_report`` wrote it (the file or its folder)."""
    path = Path(path)
    if path.is_dir():
        path = path / "metrics.json"
    if not path.is_file():
        raise FileNotFoundError(f"report not found: {path} (a metrics.json of `aqua-sim evaluate`)")
    try:
        report = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None
    missing = [f for f in REPORT_FIELDS if not isinstance(report, dict) or f not in report]
    if missing:
        raise ValueError(
            f"{path}: not a metrics.json of `aqua-sim evaluate` (no {', '.join(missing)})"
        )
    return report


def report_predictions(report: dict, *, source: str | Path) -> list[ClipPrediction]:
    """The per-clip predictions saved in a report (``source`` names its file in errors)."""
    fields = [f.name for f in dataclasses.fields(ClipPrediction)]
    try:
        return [
            ClipPrediction(
                **{f: c[f] for f in fields if f in c} | {"probabilities": tuple(c["probabilities"])}
            )
            for c in report["clips"]
        ]
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{source}: a clip entry lacks or mangles {exc}") from None


def unique_name(name: str, taken) -> str:
    """``name``, with "+" appended until it is not in ``taken`` (two runs of the same folder
    name, or a member called "ensemble", keep separate reports)."""
    while name in taken:
        name += "+"
    return name


def _same_or_each(values: list):
    """One value when every member agrees, else the list of the members' values."""
    return values[0] if all(v == values[0] for v in values) else values


def in_conditions(report: dict, conditions: Sequence[str], *, source: str | Path) -> dict:
    """The report with only its clips rendered in ``conditions`` (water ids); an id none of its
    clips has is refused, naming ``source``."""
    kept = rdata.select_conditions(
        report_predictions(report, source=source), conditions, source=str(source)
    )
    wanted = {p.rel_path for p in kept}
    return report | {"clips": [c for c in report["clips"] if c["rel_path"] in wanted]}


def read_matching_reports(
    paths: Sequence[str | Path], *, conditions: Sequence[str] | None = None
) -> list[dict]:
    """Saved reports of models scored on the same clips of the same classes and split (what
    an ensemble or a paired comparison needs); the first mismatch is refused, naming its file.
    With ``conditions`` (water ids) only the clips in those waters must match, so a report of
    a few waters pairs with one of many."""
    reports = [read_report(p) for p in paths]
    if conditions is not None:
        reports = [
            in_conditions(r, conditions, source=p) for r, p in zip(reports, paths, strict=True)
        ]
    first, first_path = reports[0], paths[0]
    clips = [(c.get("rel_path"), c.get("label_id")) for c in first["clips"]]
    for report, path in zip(reports[1:], paths[1:], strict=True):
        if report["classes"] != first["classes"]:
            only = sorted(set(report["classes"]) ^ set(first["classes"]))
            how = f"only in one: {', '.join(only)}" if only else "the same, in another order"
            raise ValueError(f"{path}: its classes differ from those of {first_path} ({how})")
        if report.get("split") != first.get("split"):
            raise ValueError(
                f"{path}: scored on split {report.get('split')!r}, {first_path} on "
                f"{first.get('split')!r}"
            )
        theirs = [(c.get("rel_path"), c.get("label_id")) for c in report["clips"]]
        if theirs != clips:
            extra = sorted(str(rel) for rel, _ in set(theirs) ^ set(clips))
            hint = f", e.g. {extra[0]}" if extra else " (these are in another order)"
            raise ValueError(
                f"{path}: scored {len(theirs)} clips, {first_path} {len(clips)}; the same "
                f"clips are needed{hint}"
            )
    return reports


def report_names(paths: Sequence[str | Path]) -> list[str]:
    """One distinct name per report: the folder that holds its metrics.json."""
    names: list[str] = []
    for path in paths:
        folder = Path(path) if Path(path).is_dir() else Path(path).parent
        names.append(unique_name(folder.resolve().name or "model", names))
    return names


def ensemble_reports(paths: Sequence[str | Path]) -> tuple[dict[str, dict], dict]:
    """Members' reports (name -> summary, named by their folders) and the summary of their
    average, from saved ``metrics.json`` files scored on the same clips of the same classes."""
    if len(paths) < 2:
        raise ValueError(f"an ensemble needs at least 2 reports, got {len(paths)}")
    reports = read_matching_reports(paths)
    first = reports[0]
    members = [report_predictions(r, source=p) for r, p in zip(reports, paths, strict=True)]
    summary = summarize(ensemble(members), first["classes"])
    checkpoints = []
    for r in reports:
        c = r.get("checkpoint")
        checkpoints += c if isinstance(c, list) else [c]
    summary |= {
        "checkpoint": checkpoints,
        "members": [str(p) for p in paths],
        "split": first.get("split"),
        "phases": _same_or_each([r.get("phases") for r in reports]),
        "crops": _same_or_each([r.get("crops") for r in reports]),
        "conditions": first.get("conditions"),
        "waters": first.get("waters"),
    }
    return dict(zip(report_names(paths), reports, strict=True)), summary
