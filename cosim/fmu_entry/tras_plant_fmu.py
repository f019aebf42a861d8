"""pythonfmu entry script of TrasPlant.fmu; its module name is unique to this FMU.

pythonfmu caches this module per process and executes its source again for every instantiation, with
this instantiation's ``resources`` folder first on ``sys.path``: the packages come from there, not from
``__file__``, which may belong to an earlier (and since deleted) extraction of the FMU.

pythonfmu 0.7.0 also releases one reference to this module's globals per instantiation that it never
took (``Py_DECREF`` of the borrowed ``PyModule_GetDict``); the list ``_globals_refs`` takes one per execution of
this source, so the dictionary is not freed under the live module.
"""

import runpy
import sys
from pathlib import Path

globals().setdefault("_globals_refs", []).append(globals())
_resources = Path(sys.path[0]) if Path(sys.path[0], "private_import.py").is_file() else Path(__file__).parent
_load = runpy.run_path(str(_resources / "private_import.py"))["load_private"]


class TrasPlant(_load(_resources, "fmu_plant.slave", ("fmu_plant",)).PlantSlave):
    """The INTECO twin rotor aerodynamic system, eqs. (8)-(14) of Butt and Aschemann."""
