"""aqua-sim: labelled synthetic videos of the Aqua AUV performing RRCommNet gestures."""

import os
from pathlib import Path

__version__ = "0.1.0"

#: Repository root holding ``assets/``, ``gestures/``, ``environments/`` and ``models/``: the
#: clone this package is installed from (``pip install -e``), or ``$AQUA_SIM_ROOT`` where set.
REPO_ROOT = Path(os.environ.get("AQUA_SIM_ROOT") or Path(__file__).resolve().parent.parent)
#: Said wherever one of those folders is missing (e.g. after a non-editable install).
DATA_FOLDERS_HINT = (
    "aqua-sim reads assets/, gestures/, environments/ and models/ from the clone it was "
    "installed from with pip install -e, or from $AQUA_SIM_ROOT"
)
ASSETS_DIR = REPO_ROOT / "assets"
GESTURES_DIR = REPO_ROOT / "gestures"
ENVIRONMENTS_DIR = REPO_ROOT / "environments"
#: Trained recognizers shipped with the clone, one folder per model with its card (README.md).
MODELS_DIR = REPO_ROOT / "models"
