"""The slave base's loop over a step's inputs, compiled with the model cores.

:class:`~fmu_plant.fmi.slave_base.DeclaredSlave` stays a Python class (it derives from pythonfmu's), so its
``do_step`` runs in the interpreter; :func:`store` runs its one loop over each input in compiled code where the FMU's
compiled cores load (about a third of the interpreter's time for ``dict.update(zip(...))``), and as plain Python
elsewhere, with the same result.
"""

from __future__ import annotations


def store(attributes: dict[str, object], names: tuple[str, ...], values: tuple[object, ...]) -> None:
    """``attributes[names[i]] = values[i]`` for each name: a step's inputs into the slave's attributes
    (``values`` as long as ``names``)."""
    for i in range(len(names)):
        attributes[names[i]] = values[i]

