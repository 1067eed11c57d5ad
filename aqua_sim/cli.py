"""The ``aqua-sim`` command line: one subcommand per job, each registered by its own module.

Handlers import their heavy dependencies (MuJoCo, torch) lazily so that ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import os
import sys

from aqua_sim import __version__
from aqua_sim.config import ConfigError
from aqua_sim.dataset import cli as dataset_cli
from aqua_sim.rrcommnet import cli as rrcommnet_cli
from aqua_sim.rrcommnet import export_cli
from aqua_sim.sim import cli as sim_cli
from aqua_sim.sim import similarity_cli

# Modules that add subcommands; each has ``register(subparsers)``.
_COMMAND_MODULES = (sim_cli, similarity_cli, dataset_cli, rrcommnet_cli, export_cli)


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


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line, parsed. A subcommand that takes ``--config FILE`` (``train``) sets
    ``read_config``, which makes the file's values its flags' defaults; the command line is
    then parsed again, so the flags given on it override the file."""
    parser = build_parser()
    args = parser.parse_args(argv)
    read_config = getattr(args, "read_config", None)
    if read_config is not None and getattr(args, "config", None):
        read_config(args.config)  # raises ConfigError naming the file and the key
        args = parser.parse_args(argv)
    return args


def main(argv: list[str] | None = None) -> int:
    try:
        args = parse_args(argv)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        code = int(args.handler(args) or 0)
        sys.stdout.flush()  # a closed pipe must surface here, not at interpreter exit
        return code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``aqua-sim list | head -1``): stop quietly, as a Unix tool does.
        # Output files are written atomically, so a stop at a print loses no finished one.
        _silence_stdout()
        return _EXIT_BROKEN_PIPE


# 128 + SIGPIPE, the status a shell reports for a command killed by a closed pipe.
_EXIT_BROKEN_PIPE = 141


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that Python's final flush does not raise again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # stdout already closed or not a real file
        pass


if __name__ == "__main__":
    sys.exit(main())
