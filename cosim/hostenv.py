"""What a C or C++ FMI host needs in its environment to load pythonfmu FMUs (``tras-cosim env``).

pythonfmu's Linux binary does not link libpython: it expects the host process to provide the Python
C API. A Python host (fmpy, libcosimpy, ecospy) does; a C/C++ host (fmusim, fmuCheck, ``ecos``,
``proxyfmu``) must preload the libpython of an interpreter that has the FMUs' requirements (numpy),
and tell the embedded interpreter where that installation and its site-packages are:

- ``LD_PRELOAD``: the shared libpython of this interpreter (the one mapped into this process, or, for
  a statically linked interpreter such as Debian's, the same version's ``libpython3.X.so.1.0``);
- ``PYTHONHOME``: the installation's prefix (``sys.base_prefix``, plus ``:exec_prefix`` if it differs);
- ``PYTHONPATH``: this environment's site-packages (a virtual environment's too).
"""

from __future__ import annotations

import os
import shlex
import site
import sys
import sysconfig
from pathlib import Path


class HostEnvError(RuntimeError):
    """This interpreter cannot serve a C host: one line saying why and what to do."""


def libpython() -> Path:
    """The shared libpython of the running interpreter; :class:`HostEnvError` if there is none."""
    if not sys.platform.startswith("linux"):
        raise HostEnvError(f"'tras-cosim env' supports Linux hosts only, not {sys.platform}")
    mapped = _mapped_libpython()
    if mapped is not None:
        return mapped
    name = f"libpython{sysconfig.get_config_var('LDVERSION')}.so.1.0"
    libdir = Path(sysconfig.get_config_var("LIBDIR") or sys.base_prefix + "/lib")
    for folder in (libdir, libdir / (sysconfig.get_config_var("MULTIARCH") or "")):
        if (folder / name).is_file():
            return folder / name
    raise HostEnvError(
        f"{sys.executable} is linked statically (Py_ENABLE_SHARED={sysconfig.get_config_var('Py_ENABLE_SHARED')}) "
        f"and there is no {name} in {libdir}: use a Python built with --enable-shared "
        "(pyenv: PYTHON_CONFIGURE_OPTS=--enable-shared pyenv install ...) or install your distribution's libpython")


def _mapped_libpython() -> Path | None:
    """The libpython file mapped into this process (``/proc/self/maps``), if the interpreter uses one."""
    prefix = f"libpython{sysconfig.get_config_var('LDVERSION')}.so"
    try:
        lines = Path("/proc/self/maps").read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        fields = line.split(maxsplit=5)
        if len(fields) == 6 and Path(fields[5]).name.startswith(prefix):
            return Path(fields[5])
    return None


def site_packages() -> list[str]:
    """This environment's site-packages folders, most specific first, each once."""
    folders = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()]
    if site.ENABLE_USER_SITE and os.path.isdir(site.getusersitepackages()):
        folders.append(site.getusersitepackages())
    return list(dict.fromkeys(f for f in folders if os.path.isdir(f)))


def host_environment() -> dict[str, str]:
    """``LD_PRELOAD``, ``PYTHONHOME`` and ``PYTHONPATH`` for a C host that loads pythonfmu FMUs."""
    home = sys.base_prefix if sys.base_exec_prefix == sys.base_prefix else f"{sys.base_prefix}:{sys.base_exec_prefix}"
    return {"LD_PRELOAD": str(libpython()), "PYTHONHOME": home, "PYTHONPATH": os.pathsep.join(site_packages())}


def export_lines(environment: dict[str, str] | None = None) -> str:
    """``export NAME=value`` lines, shell-quoted, for ``eval "$(tras-cosim env)"``."""
    environment = host_environment() if environment is None else environment
    return "".join(f"export {name}={shlex.quote(value)}\n" for name, value in environment.items())
