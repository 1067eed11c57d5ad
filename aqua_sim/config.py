"""YAML configs read at the edge: typed getters that name the file and the field on error.

Gesture and condition files map to frozen dataclasses through these helpers, so every loader
refuses unknown keys, wrong types, NaN and out-of-range values the same way.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

#: Frames per second: the highest trajectory sampling and video rate aqua-sim makes.
MAX_FPS = 240.0


def check_fps(fps: Any) -> float:
    """``fps`` as a float in (0, MAX_FPS]; ValueError naming the range otherwise."""
    ok = isinstance(fps, numbers.Real) and not isinstance(fps, bool)
    if not (ok and math.isfinite(fps) and 0.0 < fps <= MAX_FPS):
        raise ValueError(f"fps must be in (0, {MAX_FPS:g}], got {fps!r}")
    return float(fps)


class ConfigError(ValueError):
    """A config file holds a value the loader cannot accept."""

    def __init__(self, path: Path | str, field: str, message: str):
        self.path, self.field = str(path), field
        where = f"{self.path}: field '{field}'" if field else self.path
        super().__init__(f"{where}: {message}")


class Fields:
    """Typed access to one YAML mapping; ``where`` is the dotted path of the mapping itself."""

    def __init__(self, mapping: Any, path: Path | str, where: str = ""):
        self.path, self.where = path, where
        if not isinstance(mapping, Mapping):
            raise ConfigError(path, where, f"expected a mapping, got {type(mapping).__name__}")
        self.mapping = mapping

    def name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def error(self, key: str, message: str) -> ConfigError:
        return ConfigError(self.path, self.name(key), message)

    def check_keys(self, allowed: Iterable[str], required: Iterable[str] = ()) -> None:
        allowed = set(allowed)
        for key in self.mapping:
            if key not in allowed:
                raise self.error(str(key), f"unknown key; valid keys: {', '.join(sorted(allowed))}")
        for key in required:
            if key not in self.mapping:
                raise self.error(key, "missing required key")

    def has(self, key: str) -> bool:
        return key in self.mapping

    def raw(self, key: str, default: Any = None) -> Any:
        return self.mapping.get(key, default)

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
    ) -> float:
        if key not in self.mapping:
            if default is None:
                raise self.error(key, "missing required number")
            return float(default)
        value = self.mapping[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"expected a number, got {value!r}")
        value = float(value)
        if math.isnan(value) or math.isinf(value):
            raise self.error(key, f"must be a finite number, got {value}")
        if positive and value <= 0.0:
            raise self.error(key, f"must be positive, got {value:g}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"must be >= {minimum:g}, got {value:g}")
        if maximum is not None and value > maximum:
            raise self.error(key, f"must be <= {maximum:g}, got {value:g}")
        return value

    def integer(self, key: str, default: int | None = None, *, minimum: int | None = None) -> int:
        if key not in self.mapping:
            if default is None:
                raise self.error(key, "missing required integer")
            return default
        value = self.mapping[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"must be >= {minimum}, got {value}")
        return value

    def string(self, key: str, default: str | None = None) -> str:
        if key not in self.mapping:
            if default is None:
                raise self.error(key, "missing required string")
            return default
        value = self.mapping[key]
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"expected a non-empty string, got {value!r}")
        return value

    def choice(self, key: str, choices: Iterable[str], default: str | None = None) -> str:
        choices = tuple(choices)
        value = self.string(key, default)
        if value not in choices:
            raise self.error(key, f"unknown value {value!r}; valid choices: {', '.join(choices)}")
        return value

    def boolean(self, key: str, default: bool | None = None) -> bool:
        if key not in self.mapping:
            if default is None:
                raise self.error(key, "missing required boolean")
            return default
        value = self.mapping[key]
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {value!r}")
        return value

    def vector(self, key: str, length: int, default: Iterable[float] | None = None) -> tuple:
        if key not in self.mapping:
            if default is None:
                raise self.error(key, f"missing required list of {length} numbers")
            return tuple(float(v) for v in default)
        value = self.mapping[key]
        if not isinstance(value, (list, tuple)) or len(value) != length:
            raise self.error(key, f"expected a list of {length} numbers, got {value!r}")
        out = []
        for i, item in enumerate(value):
            if (
                isinstance(item, bool)
                or not isinstance(item, (int, float))
                or not math.isfinite(item)
            ):
                raise self.error(f"{key}[{i}]", f"expected a finite number, got {item!r}")
            out.append(float(item))
        return tuple(out)

    def sub(self, key: str) -> Fields:
        return Fields(self.mapping.get(key), self.path, self.name(key))

    def list_of_fields(self, key: str) -> list[Fields]:
        value = self.mapping.get(key)
        if not isinstance(value, list) or not value:
            raise self.error(key, "expected a non-empty list")
        return [Fields(item, self.path, f"{self.name(key)}[{i}]") for i, item in enumerate(value)]


def select_by_id(ids: Iterable[str] | None, available: Mapping[str, Any], what: str) -> list:
    """The entries of ``available`` named by ``ids``, in ``available``'s order (all when empty).

    Command lines name messages and conditions by id; an unknown id is refused with the valid
    ones listed (``what`` names the kind, e.g. "message").
    """
    ids = list(ids or ())
    unknown = [i for i in ids if i not in available]
    if unknown:
        raise ValueError(f"unknown {what}(s) {', '.join(unknown)}; valid: {', '.join(available)}")
    return [value for key, value in available.items() if not ids or key in ids]


def dataclass_from_fields(cls, f: Fields, optional: Iterable[str] = ()):
    """Builds a flat dataclass of floats and float tuples; every other field must be given.

    Field types are read from the annotations: ``tuple[float, ...]`` becomes a vector of that
    length, ``float`` a finite number. Unknown keys are refused.
    """
    kwargs, names = {}, []
    optional = set(optional)
    for field in dataclasses.fields(cls):
        names.append(field.name)
        if field.name in optional and not f.has(field.name):
            continue
        annotation = str(field.type)
        if annotation.startswith("tuple"):
            kwargs[field.name] = f.vector(field.name, annotation.count("float"))
        else:
            kwargs[field.name] = f.number(field.name)
    f.check_keys(names, required=[n for n in names if n not in optional])
    return cls(**kwargs)


def load_yaml(path: Path | str) -> Fields:
    """Reads one YAML file whose top level is a mapping."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(path, "", f"cannot read: {exc.strerror}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(path, "", f"not valid YAML: {exc}") from exc
    return Fields(data, path)
