"""Import an FMU's own copy of its packages, isolated from every other FMU in the process.

pythonfmu loads all FMUs of a process into one interpreter with one ``sys.modules``. The FMU entry scripts
run this file with :func:`runpy.run_path` (so it is never cached under a shared name) and call
:func:`load_private`, which imports the packages found in the FMU's ``resources`` folder and then takes them
out of ``sys.modules`` again, restoring whatever was there before. The FMU keeps references to its own
module objects; another FMU, or the host, that imports a package of the same name gets its own.

Two quirks of pythonfmu 0.7.0 shape the entry scripts:

- it caches the entry module per process and executes its source again at every instantiation, with that
  instantiation's ``resources`` folder first on ``sys.path``; the scripts take their packages from there,
  not from ``__file__``, which may belong to an earlier (and since deleted) extraction of the FMU;
- at each of those executions it releases a reference to the module's globals that it never took
  (``Py_DECREF`` of the borrowed ``PyModule_GetDict``); the scripts keep one more reference in the list
  ``_globals_refs`` per execution, so the dictionary is never freed under the live module.
"""

import importlib
import sys
from pathlib import Path
from types import ModuleType


def load_private(resources: Path, module: str, packages: tuple[str, ...]) -> ModuleType:
    """Import ``module`` from ``resources`` with private copies of the top-level ``packages``."""

    def owned(name: str) -> bool:
        return name.split(".", 1)[0] in packages

    saved = {name: mod for name, mod in sys.modules.items() if owned(name)}
    for name in saved:
        del sys.modules[name]
    sys.path.insert(0, str(resources))
    try:
        result = importlib.import_module(module)
    finally:
        sys.path.remove(str(resources))
        for name in [name for name in sys.modules if owned(name)]:
            del sys.modules[name]
        sys.modules.update(saved)
    return result
