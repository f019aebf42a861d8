"""pythonfmu entry script of TrasController.fmu; its module name is unique to this FMU.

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
_slave = _load(_resources, "fmu_controller.slave", ("fmu_plant", "fmu_controller"))


class TrasController(_slave.ControllerSlave):
    """Integral sliding mode control with a discrete EKF for the TRAS (Butt and Aschemann, eqs. 17-39)."""
