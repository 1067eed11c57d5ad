"""Wall time of the 10-crop test protocol for several checkpoints: together or one by one.

``aqua-sim evaluate`` with several ``--checkpoint`` (and so ``--ensemble``) decodes each clip
once for all models of the same crop size (``evaluate.evaluate_records``). This script times
that against scoring the same checkpoints one after the other (each clip decoded once per
model, as ``evaluate`` did before), on the first ``--clips`` clips of a split, and prints the
median of ``--repeats`` runs of each, alternating the two so that a change in the machine's
load touches both. Decoding is in this process (``workers=0``, as ``evaluate``'s default).

Run: ``.venv/bin/python benchmarks/bench_evaluate.py --data data-big --checkpoint A.pt
--checkpoint B.pt`` (a few minutes for 2 checkpoints of ``rrcommnet-cpu`` and 20 clips).
Figures go to BENCHMARKS.md ("RRCommNet trainer"), with the load average.
"""

from __future__ import annotations

import argparse
import statistics
import time

from bench_trainer import load_average  # this folder is on sys.path when run as a script


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", required=True, help="a dataset made by generate.py")
    parser.add_argument("--checkpoint", action="append", required=True, help="repeat for more")
    parser.add_argument("--split", default="test")
    parser.add_argument("--clips", type=int, default=20, help="clips scored (default 20)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each (default 3)")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: one per core)")
    args = parser.parse_args()

    import torch

    from aqua_sim.rrcommnet import data as rdata
    from aqua_sim.rrcommnet import evaluate as reval
    from aqua_sim.rrcommnet import runtime
    from aqua_sim.rrcommnet.train import load_checkpoint, model_from_checkpoint

    runtime.tune_glibc_malloc()
    runtime.set_threads(args.threads)
    records = rdata.open_dataset(args.data).split(args.split)[: args.clips]
    device = torch.device("cpu")
    amp = runtime.autocast_dtype(device, cpu_bf16=True)
    models = []
    for path in args.checkpoint:
        model, classes = model_from_checkpoint(load_checkpoint(path))
        models.append(runtime.prepare_model(model, device, channels_last=True))

    def score(groups) -> float:
        t0 = time.perf_counter()
        for group in groups:
            reval.evaluate_records(
                group, records, classes=classes, device=device, amp_dtype=amp, progress=False
            )
        return time.perf_counter() - t0

    print(f"load average at start: {load_average()}")
    print(f"{len(models)} checkpoints, {len(records)} {args.split} clips, amp {amp}")
    score([models[:1]])  # warm-up: thread pools, allocator, page cache of the clips
    together, apart = [], []
    for _ in range(args.repeats):
        together.append(score([models]))
        apart.append(score([[m] for m in models]))
    t, a = statistics.median(together), statistics.median(apart)
    print(f"together (each clip decoded once): {t:.1f} s, {t / len(records):.3f} s per clip")
    print(f"one by one (decoded per model):    {a:.1f} s, {a / len(records):.3f} s per clip")
    print(f"one by one / together: {a / t:.2f}x")
    print(f"load average at end: {load_average()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
