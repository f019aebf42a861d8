"""Checks that more than one FMU's tests use."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable
from typing import Any

import numpy as np

from cosim.run.fmu_instance import FMI2_OK, FmuInstance


def continuations_from_saved_state(instance: FmuInstance, run_on: Callable[[], Any]) -> tuple[Any, Any, Any]:
    """Save the FMU state, run on; restore it and run on again; restore it via serialized bytes, run on."""
    fmu = instance.fmu
    state = fmu.getFMUstate()
    serialized = fmu.serializeFMUstate(state)
    first = run_on()
    fmu.setFMUstate(state)
    again = run_on()
    fmu.setFMUstate(fmu.deSerializeFMUstate(serialized))
    from_bytes = run_on()
    fmu.freeFMUstate(state)
    return first, again, from_bytes


def open_loop(plant: FmuInstance, u_main: Callable[[float], float], u_tail: Callable[[float], float], step: float,
              t_end: float, names: list[str]) -> np.ndarray:
    """Drive an initialised plant FMU with the PWMs u_main(t), u_tail(t) set at each step's start; the Reals
    ``names`` after every step, one row per step."""
    port = plant.real_port(names)
    rows = []
    for k in range(round(t_end / step)):
        t = k * step
        plant.set({"u_main": u_main(t), "u_tail": u_tail(t)})
        assert plant.do_step(t, step) == FMI2_OK
        port.read()
        rows.append(tuple(port.values))
    return np.array(rows)


def archive_contents(data: bytes) -> dict[str, bytes]:
    """A zip archive's entries by name, archives inside it (.fmu) opened too: independent of zlib's bytes."""
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        found = {}
        for name in sorted(archive.namelist()):
            entry = archive.read(name)
            found.update({f"{name}!{inner}": value for inner, value in archive_contents(entry).items()}
                         if name.endswith(".fmu") else {name: entry})
        return found
