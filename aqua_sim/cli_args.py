"""argparse types shared by the subcommands: each turns one flag's text into a value or refuses
it with a message that says what was expected."""

from __future__ import annotations

import argparse


def comma_list(text: str) -> list[str]:
    """An argparse type: "a, b,c" -> ["a", "b", "c"]; an empty list is refused."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise argparse.ArgumentTypeError("expected a comma-separated list of names")
    return items
