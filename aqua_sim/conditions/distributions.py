"""Distributions of condition fields: each has ``sample(rng)`` and ``contains(value)``, in the
manner of dm_control's ``composer.variation``. Samplers take the random generator explicitly.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Uniform:
    lo: float
    hi: float

    def sample(self, rng: np.random.Generator) -> float:
        return round(float(rng.uniform(self.lo, self.hi)), 4)

    def contains(self, value) -> bool:
        return self.lo - 1e-9 <= value <= self.hi + 1e-9


@dataclasses.dataclass(frozen=True)
class Choice:
    options: tuple

    def sample(self, rng: np.random.Generator):
        return self.options[int(rng.integers(len(self.options)))]

    def contains(self, value) -> bool:
        return value in self.options


@dataclasses.dataclass(frozen=True)
class Interval:
    """A [min, max] pair with both ends in [lo, hi], at least ``min_width`` apart."""

    lo: float
    hi: float
    min_width: float = 0.0
    integer: bool = False

    def sample(self, rng: np.random.Generator) -> list:
        if self.integer:
            a, b = sorted(int(x) for x in rng.integers(self.lo, self.hi + 1, size=2))
            return [a, max(b, a + int(self.min_width))]
        a = float(rng.uniform(self.lo, self.hi - self.min_width))
        b = float(rng.uniform(a + self.min_width, self.hi))
        return [round(a, 3), round(b, 3)]

    def contains(self, value) -> bool:
        a, b = value
        return self.lo - 1e-9 <= a <= b <= self.hi + 1e-9


@dataclasses.dataclass(frozen=True)
class Box:
    """A vector (colour, sizes) with each component uniform in [lo[i], hi[i]]."""

    lo: tuple[float, ...]
    hi: tuple[float, ...]

    def sample(self, rng: np.random.Generator) -> list:
        return [round(float(x), 3) for x in rng.uniform(self.lo, self.hi)]

    def contains(self, value) -> bool:
        if len(value) != len(self.lo):
            return False
        pairs = zip(value, self.lo, self.hi, strict=True)
        return all(lo - 1e-9 <= v <= hi + 1e-9 for v, lo, hi in pairs)


@dataclasses.dataclass(frozen=True)
class Subset:
    options: tuple[str, ...]
    min_size: int

    def sample(self, rng: np.random.Generator) -> list:
        k = int(rng.integers(self.min_size, len(self.options) + 1))
        picked = rng.choice(len(self.options), size=k, replace=False)
        return [self.options[i] for i in sorted(picked)]

    def contains(self, value) -> bool:
        return len(value) >= self.min_size and set(value) <= set(self.options)


@dataclasses.dataclass(frozen=True)
class Objects:
    """Per kind: count, size and colour priors; between ``min_kinds`` and all kinds appear."""

    kinds: dict  # kind -> {"count": Interval, "size_m": Interval, "colour": Box}
    min_kinds: int = 1

    def sample(self, rng: np.random.Generator) -> list:
        names = Subset(tuple(self.kinds), self.min_kinds).sample(rng)
        return [
            {"kind": k, **{key: p.sample(rng) for key, p in self.kinds[k].items()}} for k in names
        ]

    def contains(self, value) -> bool:
        for obj in value:
            prior = self.kinds.get(obj["kind"])
            if prior is None:
                return False
            if any(k in obj and not p.contains(obj[k]) for k, p in prior.items()):
                return False
        return True
