"""The slave base's work on every doStep that touches each value, compiled with the model cores.

:class:`~fmu_plant.fmi.slave_base.DeclaredSlave` stays a Python class (it derives from pythonfmu's), so its
``do_step`` runs in the interpreter; these functions do its per-value loops in compiled code where the FMU's compiled
cores load, and as plain Python elsewhere, with the same results.
"""

from __future__ import annotations

from ..model.finite import finite


def store(attributes: dict[str, object], names: tuple[str, ...], values: list[object]) -> None:
    """``attributes[names[i]] = values[i]`` for each name: a step's inputs into the slave's attributes
    (``values`` as long as ``names``)."""
    for i in range(len(names)):
        attributes[names[i]] = values[i]


def all_finite(values: tuple[float, ...]) -> bool:
    """Whether every value is finite (neither infinite nor NaN)."""
    for value in values:
        if not finite(value):
            return False
    return True
