"""aqua-sim: labelled synthetic videos of the Aqua AUV performing RRCommNet gestures."""

from pathlib import Path

__version__ = "0.1.0"

#: Repository root holding ``assets/``, ``gestures/`` and ``environments/``.
REPO_ROOT = Path(__file__).resolve().parent.parent
ASSETS_DIR = REPO_ROOT / "assets"
GESTURES_DIR = REPO_ROOT / "gestures"
ENVIRONMENTS_DIR = REPO_ROOT / "environments"
