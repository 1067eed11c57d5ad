"""Training recipes as files (``recipes/*.yaml``), read by ``aqua-sim train --config FILE``.

A recipe is a YAML mapping from ``train``'s flags, spelled as on the command line without the
leading dashes (``frames: 16``, ``cache-frames: true``, ``crop-scales: [1, 0.875]``), to their
values. They become the defaults of those flags, so any flag given on the command line
overrides the recipe. Unknown keys and bad values are refused with the file and the key named.
No torch here: the recipe is read while the command line is parsed.
"""

from __future__ import annotations

import argparse
from typing import Any

from aqua_sim.config import ConfigError, Fields, load_yaml

# Flags a recipe may not hold: what the recipe file is, and what this invocation does with
# the run (a recipe describes a run; resuming one is said on the command line).
NOT_IN_RECIPES = ("help", "config", "resume")


def recipe_keys(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """The keys a recipe of ``parser``'s command may hold, and the flag each one sets (hidden
    aliases are left out: a recipe has one spelling)."""
    keys = {}
    for action in parser._actions:  # argparse lists its actions nowhere public
        long = [s for s in action.option_strings if s.startswith("--")]
        if not long or action.help == argparse.SUPPRESS:
            continue
        key = long[0].removeprefix("--")
        if key not in NOT_IN_RECIPES:
            keys[key] = action
    return keys


def read_recipe(path, parser: argparse.ArgumentParser) -> dict[str, Any]:
    """A recipe's values by flag destination (``{"num_frames": ...}`` is not one: ``{"frames":
    16}`` is), each checked as the command line would check it; ConfigError otherwise."""
    fields = load_yaml(path)
    keys = recipe_keys(parser)
    fields.check_keys(keys)
    values = {keys[key].dest: _value(fields, key, keys[key]) for key in fields.mapping}
    _check_exclusive(fields, parser, keys)
    return values


def _value(fields: Fields, key: str, action: argparse.Action) -> Any:
    raw = fields.raw(key)
    if action.nargs == 0 or isinstance(action, argparse.BooleanOptionalAction):
        return fields.boolean(key)  # a switch: true sets it, false leaves it off
    if raw is None or isinstance(raw, (bool, dict)):
        raise fields.error(key, f"expected {_kind(action)}, got {raw!r}")
    if isinstance(raw, list):
        text = ",".join(str(item) for item in raw)
    else:
        text = str(raw)
    if action.type is int and not isinstance(raw, int):
        raise fields.error(key, f"expected {_kind(action)}, got {raw!r}")
    try:
        value = action.type(text) if action.type is not None else text
    except (argparse.ArgumentTypeError, TypeError, ValueError) as exc:
        detail = str(exc) if isinstance(exc, argparse.ArgumentTypeError) else f"got {raw!r}"
        raise fields.error(key, f"expected {_kind(action)}: {detail}") from None
    if action.choices is not None and value not in action.choices:
        choices = ", ".join(str(c) for c in action.choices)
        raise fields.error(key, f"unknown value {raw!r}; valid choices: {choices}")
    return value


def _kind(action: argparse.Action) -> str:
    if action.type is int:
        return "a whole number"
    if action.type is float:
        return "a number"
    if action.choices is not None:
        return "one of " + ", ".join(str(c) for c in action.choices)
    if action.type is not None:
        return "a value of the flag's form (see aqua-sim train --help)"
    return "a string"


def _check_exclusive(fields: Fields, parser: argparse.ArgumentParser, keys) -> None:
    """Two switches of one mutually exclusive group (``bf16`` and ``fp32``) are not both on."""
    for group in parser._mutually_exclusive_groups:
        on = [k for k, a in keys.items() if a in group._group_actions and fields.raw(k) is True]
        if len(on) > 1:
            raise fields.error(on[1], f"{on[0]} and {on[1]} exclude each other")


def config_error_key(message: str, keys) -> str:
    """The recipe key a message about flags (``--epochs must be at least 1``) is about: the
    first of ``keys`` whose flag it starts with, else the first it names, else ``""``."""
    for key in keys:
        if message.startswith(f"--{key} ") or message.startswith(f"--{key}:"):
            return key
    for key in keys:
        if f"--{key}" in message:
            return key
    return ""


__all__ = ["ConfigError", "NOT_IN_RECIPES", "config_error_key", "read_recipe", "recipe_keys"]
