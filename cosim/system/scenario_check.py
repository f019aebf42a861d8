"""A scenario's start values and signal targets checked against the FMUs' variables, before any FMU call.

Every problem is one :class:`~cosim.common.errors.ConfigError` line naming the key: an unknown component or
variable (with the closest names), a signal to something other than an input, or a start value of
another type than its variable's (:func:`cosim.common.fmi_values.fmi_value`).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from typing import Any

from ..common.errors import ConfigError
from ..common.fmi_values import FmiValueError, fmi_value
from .scenario import Scenario

SETTABLE = ("parameter", "input")
"""The causalities a start value may set."""


def check_scenario(scenario: Scenario, variables: Mapping[str, Mapping[str, Any]]) -> None:
    """Check ``scenario`` against ``variables`` (fmpy model variables by name, by component name)."""
    where = f"scenario {scenario.name}"
    for component, values in scenario.start_values.items():
        settable = {name: v for name, v in _component(variables, component, f"{where}: key 'start_values."
                                                      f"{component}'").items() if v.causality in SETTABLE}
        for name, value in values.items():
            key = f"{where}: key 'start_values.{component}.{name}'"
            if name not in settable:
                raise ConfigError(f"{key}: {component} has no parameter or input of that name{closest(name, settable)}")
            try:
                fmi_value(settable[name], value)
            except FmiValueError as error:
                raise ConfigError(f"{key}: {error}") from None
    for i, signal in enumerate(scenario.signals):
        key = f"{where}: key 'signals[{i}].to'"
        component, name = signal.target.component, signal.target.variable
        inputs = [v.name for v in _component(variables, component, key).values() if v.causality == "input"]
        if name not in inputs:
            raise ConfigError(f"{key}: {component} has no input {name!r}{closest(name, inputs)}")


def _component(variables: Mapping[str, Mapping[str, Any]], name: str, key: str) -> Mapping[str, Any]:
    if name not in variables:
        raise ConfigError(f"{key}: no such component (the system has {', '.join(variables)})")
    return variables[name]


def closest(name: str, names: Iterable[str]) -> str:
    """'; did you mean ...?' with up to three of ``names`` closest to ``name``, or '' when none is close."""
    close = difflib.get_close_matches(name, list(names), n=3)
    return f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
