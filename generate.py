#!/usr/bin/env python3
"""Render the aqua-sim gesture dataset: ``python generate.py`` makes the default one in ./data.

``python generate.py [flags]`` is ``aqua-sim generate [flags]`` (see ``--help``);
``python generate.py list | preview | validate | export-frames ...`` run those subcommands.
Everything else lives in the package (``aqua_sim.dataset``).
"""

import sys

from aqua_sim.cli import main

SUBCOMMANDS = ("generate", "list", "preview", "validate", "export-frames")

if __name__ == "__main__":
    argv = sys.argv[1:]
    if not argv or argv[0] not in SUBCOMMANDS:
        argv = ["generate", *argv]
    sys.exit(main(argv))
