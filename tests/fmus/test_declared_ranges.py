"""The modelDescription's min and max are what the FMUs accept: every parameter with a declared bound accepts
the bound itself and refuses the value just outside it (the next double, or the next integer), with fmi2Error
at fmi2ExitInitializationMode and a message naming the parameter."""

from __future__ import annotations

from pathlib import Path

import pytest
from call_sequences.fmi2 import ERROR, OK, Fmu, just_outside, unpack


@pytest.fixture(scope="module")
def fmus(plant_fmu: Path, controller_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Fmu]:
    return {path.stem: Fmu(unpack(path, tmp_path_factory.mktemp(path.stem))) for path in (plant_fmu, controller_fmu)}


def bounded_parameters(fmu: Fmu) -> list[tuple[str, str]]:
    return [(v.name, bound) for v in fmu.variables.values() if v.causality == "parameter"
            for bound in ("min", "max") if getattr(v, bound) is not None]


@pytest.mark.parametrize("model", ["TrasPlant", "TrasController"])
def test_every_declared_bound_is_accepted_and_the_value_just_outside_it_is_refused(fmus: dict[str, Fmu],
                                                                                  model: str) -> None:
    fmu = fmus[model]
    instance = fmu.instantiate("ranges")
    bounds = bounded_parameters(fmu)
    assert len(bounds) > (15 if model == "TrasPlant" else 40)
    wrong = []
    for name, bound in bounds:
        variable = fmu.variables[name]
        for value, expected in ((getattr(variable, bound), OK), (just_outside(variable, bound), ERROR)):
            assert instance.reset() == OK
            statuses = instance.initialize(0.0, {name: value})
            text = instance.last_message()
            if statuses[:3] != [OK, OK, OK] or statuses[3] != expected or (expected == ERROR and name not in text):
                wrong.append(f"{name} = {value!r} ({bound} {getattr(variable, bound)!r}): {statuses}, {text}")
    instance.free()
    assert wrong == [], "\n".join(wrong)
