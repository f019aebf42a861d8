"""The model cores as an FMU has them, imported into this process: the installed sources, or a built FMU's.

The plain Python loop (:mod:`cosim.run.monolithic`) runs on :class:`Cores`; :func:`fmu_cores` imports the
plant's cores from a built plant FMU and the controller's from a built controller FMU, each from its
``resources/`` with the FMU's own private import, so compiled cores run here exactly as in the FMUs and never
replace the installed modules.
"""

from __future__ import annotations

import runpy
import zipfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

PLANT_MODULES = ("fmu_plant.plant", "fmu_plant.slave")
CONTROLLER_MODULES = ("fmu_controller.controller", "fmu_controller.slave")
MODULES = PLANT_MODULES + CONTROLLER_MODULES


@dataclass(frozen=True)
class Cores:
    """The classes the plain Python loop needs, from one import of the packages."""

    PlantCore: type
    PlantSlave: type
    ControllerCore: type
    ControllerSlave: type
    sample_times: Any
    modules: dict[str, ModuleType]
    """The modules imported, by name; from FMUs also every compiled one as 'TrasPlant:fmu_plant.plant', ..."""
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


def fmu_cores(fmu_dir: Path, folder: Path) -> Cores:
    """The cores in the plant and controller FMUs of ``fmu_dir``, extracted into ``folder`` (kept while they
    are used) and imported privately by each FMU's own ``private_import.py``."""
    modules: dict[str, ModuleType] = {}
    notes = []
    for fmu, wanted, packages in (("TrasPlant.fmu", PLANT_MODULES, ("fmu_plant",)),
                                  ("TrasController.fmu", CONTROLLER_MODULES, ("fmu_plant", "fmu_controller"))):
        target = Path(folder, Path(fmu).stem)
        with zipfile.ZipFile(Path(fmu_dir, fmu)) as archive:
            archive.extractall(target, [name for name in archive.namelist() if name.startswith("resources/")])
        resources = (target / "resources").resolve()
        load = runpy.run_path(str(resources / "private_import.py"))["load_private_modules"]
        loaded, note = load(resources, wanted, packages)
        modules |= {f"{Path(fmu).stem}:{name}": module for name, module in loaded.items()}
        modules |= {name: loaded[name] for name in wanted}
        notes += [f"{Path(fmu).stem}: {note}"] if note else []
    return Cores.from_modules(modules, "; ".join(notes) or None)
