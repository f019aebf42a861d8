"""pythonfmu entry script of TrasPlant.fmu; its module name is unique to this FMU."""

import runpy
from pathlib import Path

_load = runpy.run_path(str(Path(__file__).with_name("private_import.py")))["load_private"]


class TrasPlant(_load(Path(__file__).parent, "fmu_plant.slave", ("fmu_plant",)).PlantSlave):
    """The INTECO twin rotor aerodynamic system, eqs. (8)-(14) of Butt and Aschemann."""
