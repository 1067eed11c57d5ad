"""The early stop of the 150-vs-110-epoch test (RESULTS.md, fixed 01:23 UTC on 18 Dec).

    .venv/bin/python tools/stopping_rule_150.py B0 C0 B1 C1

B = clips of the 300 only the 150-epoch run got right, C = only its 110-epoch twin, for seeds
0 and 1 (seed 0: 13 21). Seed 2 is assumed to disagree on as many clips as seeds 0 and 1 did on
average; the test goes on only if the smallest net margin B2 - C2 that would make the pooled
three-seed exact McNemar p < 0.05 favour 150 epochs is at most 21 (the largest single-pair
margin the schedule tests had shown).
"""

import argparse

from aqua_sim.rrcommnet.compare import mcnemar_exact_p

LARGEST_MARGIN_SEEN = 21  # 80 against 110 epochs, seed 0: 10 against 31


def needed_margin(b0: int, c0: int, b1: int, c1: int) -> tuple[int, int | None]:
    """Seed 2's assumed disagreeing clips, and the smallest margin that passes (None: none)."""
    d2 = round((b0 + c0 + b1 + c1) / 2)
    for b2 in range(d2 + 1):
        c2 = d2 - b2
        b, c = b0 + b1 + b2, c0 + c1 + c2
        if b > c and mcnemar_exact_p(b, c) < 0.05:
            return d2, b2 - c2
    return d2, None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name in ("b0", "c0", "b1", "c1"):
        parser.add_argument(name, type=int)
    a = parser.parse_args()
    d2, margin = needed_margin(a.b0, a.c0, a.b1, a.c1)
    b, c = a.b0 + a.b1, a.c0 + a.c1
    p = mcnemar_exact_p(b, c)
    print(f"seeds 0-1 pooled: {b} only at 150 epochs, {c} only at 110 (p = {p:.3g})")
    print(f"seed 2 assumed to disagree on {d2} clips; smallest passing margin: {margin}")
    go_on = margin is not None and margin <= LARGEST_MARGIN_SEEN
    print("decision:", "go on: train seed 2" if go_on else "stop: no gain, seed 2 not trained")


if __name__ == "__main__":
    main()
