"""The ``aqua-sim`` command line: one subcommand per job, each registered by its own module.

Handlers import their heavy dependencies (MuJoCo, torch) lazily so that ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import sys

from aqua_sim import __version__, dataset_cli, sim_cli
from aqua_sim.rrcommnet import cli as rrcommnet_cli

# Modules that add subcommands; each has ``register(subparsers)``.
_COMMAND_MODULES = (sim_cli, dataset_cli, rrcommnet_cli)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="aqua-sim",
        description="Synthetic Aqua AUV gesture videos (MuJoCo) and the RRCommNet recognizer.",
    )
    parser.add_argument("--version", action="version", version=f"aqua-sim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in _COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
