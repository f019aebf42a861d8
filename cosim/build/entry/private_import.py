"""Import an FMU's own copy of its packages, isolated from every other FMU in the process, once per content.

pythonfmu loads all FMUs of a process into one interpreter with one ``sys.modules``. The FMU entry scripts
run this file with :func:`runpy.run_path` (so it is never cached under a shared name) and call
:func:`slave_class`, which imports the packages found in the FMU's ``resources`` folder with
:func:`load_private` and then takes them out of ``sys.modules`` again, restoring whatever was there before.
The FMU keeps references to its own module objects; another FMU, or the host, that imports a package of
the same name gets its own.

Three quirks of pythonfmu 0.7.0 shape the entry scripts:

- it imports the entry module once per process, then executes its source again at every instantiation
  (with separate locals), with that instantiation's ``resources`` folder inserted first on ``sys.path``
  and never removed; it instantiates the class that the *module* holds under the name it finds among
  those locals. So the scripts take their packages from ``sys.path[0]``, not from ``__file__`` (which may
  belong to an earlier, since deleted, extraction of the FMU), bind the class both in the module and in
  the locals, and take the folder off ``sys.path`` again;
- at each of those executions it leaks a list of the new class's MRO, so a class created per
  instantiation would keep a whole private copy of the packages alive (about 250 KiB for the plant and
  400 KiB for the controller, every time). :func:`slave_class` therefore creates the class once per
  process and per *content* of the resources folder (:func:`content_key`) and reuses it: instantiating
  the same FMU again, from any extraction folder, costs no import; another build of the FMU (other
  content, same module name) gets classes of its own;
- at each of those executions it releases a reference to the module's globals that it never took
  (``Py_DECREF`` of the borrowed ``PyModule_GetDict``); the scripts keep one more reference in the list
  ``_globals_refs`` per execution (8 bytes each), so the dictionary is never freed under the live module.
"""

import hashlib
import importlib
import os
import runpy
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
        sys.path_importer_cache.pop(str(resources), None)
        for name in [name for name in sys.modules if owned(name)]:
            del sys.modules[name]
        sys.modules.update(saved)
    return result


def content_key(resources: Path) -> str:
    """SHA-256 of every file under ``resources`` (relative name and bytes), byte-code caches excluded."""
    digest = hashlib.sha256()
    for folder, subfolders, files in os.walk(resources):
        subfolders[:] = sorted(d for d in subfolders if d != "__pycache__")
        for name in sorted(files):
            path = Path(folder, name)
            digest.update(str(path.relative_to(resources)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def slave_class(namespace: dict, resources: Path, name: str, in_pythonfmu: bool) -> type:
    """The FMU's slave class ``name``, a subclass of its recipe's slave class (``fmu_recipes.py`` in
    ``resources``, imported privately from there with the recipe's packages), created once per process and
    content of ``resources``.

    ``namespace`` is the entry module's globals: the class is stored there under ``name`` (pythonfmu
    instantiates the module's attribute), and the classes made so far are kept in its ``_slave_classes``.
    ``in_pythonfmu`` says the script runs in pythonfmu's per-instantiation execution (its locals are not its
    globals), whose ``sys.path`` insertion is then taken back: one per instantiation would pile up.
    """
    if in_pythonfmu and sys.path and Path(sys.path[0]) == resources:
        del sys.path[0]
        sys.path_importer_cache.pop(str(resources), None)
    classes = namespace.setdefault("_slave_classes", {})
    key = content_key(resources)
    if key not in classes:
        recipe = runpy.run_path(str(resources / "fmu_recipes.py"))["recipe_of"](name)
        module, _, base_name = recipe.slave_class.rpartition(".")
        parent = getattr(load_private(resources, module, recipe.top_level_packages), base_name)
        classes[key] = type(parent)(name, (parent,), {"__doc__": recipe.description,
                                                       "__module__": namespace["__name__"], "__qualname__": name})
    namespace[name] = classes[key]
    return classes[key]
