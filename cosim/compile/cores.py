"""The model cores as an FMU has them, imported into this process: the installed sources, or a built FMU's.

The plain Python loop (:mod:`cosim.monolithic`) runs on :class:`Cores`; :func:`fmu_cores` imports the cores
of a built controller FMU (which carries both packages, ``fmu_plant`` and ``fmu_controller``) from its
``resources/`` with the FMU's own private import, so compiled cores run here exactly as in the FMU and never
replace the installed modules.
"""

from __future__ import annotations

import runpy
import zipfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

PACKAGES = ("fmu_plant", "fmu_controller")
MODULES = ("fmu_plant.plant", "fmu_plant.slave", "fmu_controller.controller", "fmu_controller.slave")


@dataclass(frozen=True)
class Cores:
    """The classes the plain Python loop needs, from one import of the packages."""

    PlantCore: type
    PlantSlave: type
    ControllerCore: type
    ControllerSlave: type
    sample_times: Any
    modules: dict[str, ModuleType]
    """Every module imported, by name (the compiled ones among them are extension modules)."""
    note: str | None = None
    """Why compiled cores did not load (None when they did, or when there were none)."""

    @classmethod
    def from_modules(cls, modules: dict[str, ModuleType], note: str | None = None) -> Cores:
        controller = modules["fmu_controller.controller"]
        return cls(modules["fmu_plant.plant"].PlantCore, modules["fmu_plant.slave"].PlantSlave,
                   controller.ControllerCore, modules["fmu_controller.slave"].ControllerSlave,
                   controller.sample_times, modules, note)


def installed_cores() -> Cores:
    """The cores of the installed (or checked-out) sources, as this interpreter imports them."""
    import importlib

    return Cores.from_modules({name: importlib.import_module(name) for name in MODULES})


def fmu_cores(controller_fmu: Path, folder: Path) -> Cores:
    """The cores in ``controller_fmu``, extracted into ``folder`` (kept while they are used) and imported
    privately by the FMU's own ``private_import.py``."""
    with zipfile.ZipFile(controller_fmu) as archive:
        archive.extractall(folder, [name for name in archive.namelist() if name.startswith("resources/")])
    resources = Path(folder, "resources").resolve()
    load = runpy.run_path(str(resources / "private_import.py"))["load_private_modules"]
    modules, note = load(resources, MODULES, PACKAGES)
    return Cores.from_modules(modules, note)
