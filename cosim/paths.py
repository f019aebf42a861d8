"""Where the project keeps its built FMUs and its sources."""

from __future__ import annotations

import os
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
"""The checkout's root when the package runs from a clone (editable install)."""


def artifacts_dir() -> Path:
    """The FMU folder: ``$TRAS_COSIM_ARTIFACTS`` if set, else ``artifacts/`` in the working directory's
    checkout, else ``artifacts/`` beside the package."""
    if "TRAS_COSIM_ARTIFACTS" in os.environ:
        return Path(os.environ["TRAS_COSIM_ARTIFACTS"]).resolve()
    cwd_artifacts = Path.cwd() / "artifacts"
    if cwd_artifacts.is_dir():
        return cwd_artifacts
    return PROJECT_ROOT / "artifacts"


PLANT_FMU_NAME = "TrasPlant.fmu"
CONTROLLER_FMU_NAME = "TrasController.fmu"
