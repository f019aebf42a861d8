"""Shared fixtures: FMUs built once per test session from the working tree, and fmpy helpers."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.fmu_build import CONTROLLER, PLANT, build_fmu

SHARED = Path(__file__).resolve().parents[2] / "shared"
"""The read-only reference material beside the project (absent in a user's clone)."""


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A session folder for FMUs built from the working tree (never the committed artifacts)."""
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def plant_fmu(fmu_dir: Path) -> Path:
    """TrasPlant.fmu, built from the working tree."""
    return build_fmu(PLANT, fmu_dir)


@pytest.fixture(scope="session")
def controller_fmu(fmu_dir: Path) -> Path:
    """TrasController.fmu, built from the working tree."""
    return build_fmu(CONTROLLER, fmu_dir)


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """``../shared``; tests that compare against it skip where it is absent."""
    if not SHARED.is_dir():
        pytest.skip("../shared is not present (a user's clone): nothing to compare against")
    return SHARED
