"""Python values checked against the FMI type of the variable they set, before any FMU sees them.

A scenario's start value must already be of the variable's type: a Real takes an int or a float, an
Integer a whole number within 32 bits, a Boolean ``true`` or ``false``, a String a string. Nothing is
converted silently (``"4096"``, ``40.5``, ``4294971392`` or ``1e300`` for an Integer, ``true`` for a
Real, ``"false"`` for a Boolean are refused). The declared ``min``/``max`` are the FMU's to enforce, with
its own reasons; they are quoted here to say what the variable takes.
"""

from __future__ import annotations

import math
from typing import Any

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
"""The range of an fmi2Integer."""


class FmiValueError(ValueError):
    """A value that the variable's FMI type cannot hold; ``str()`` is one line without the key."""


def describe(variable: Any) -> str:
    """What a variable takes, e.g. 'an Integer in [0, 2147483647]' or 'a Real in [0.0, inf] kg'."""
    if variable.type == "Real":
        low = "-inf" if variable.min is None else repr(float(variable.min))
        high = "inf" if variable.max is None else repr(float(variable.max))
        unit = f" {variable.unit}" if variable.unit else ""
        return f"a Real in [{low}, {high}]{unit}"
    if variable.type == "Integer":
        low = INT32_MIN if variable.min is None else int(variable.min)
        high = INT32_MAX if variable.max is None else int(variable.max)
        return f"an Integer in [{low}, {high}]"
    if variable.type == "Boolean":
        return "a Boolean (true or false)"
    return "a String"


def fmi_value(variable: Any, value: Any) -> bool | int | float | str:
    """``value`` as the Python value of the variable's FMI type; :class:`FmiValueError` if it is not one.

    ``variable`` is an fmpy model variable (``type``, ``min``, ``max``, ``unit``). A Real may be NaN
    here: the FMUs refuse non-finite values themselves, naming the variable.
    """
    kind = variable.type
    if kind == "Real" and isinstance(value, int | float) and not isinstance(value, bool):
        try:
            return float(value)
        except OverflowError:
            pass
    elif kind == "Integer" and isinstance(value, int | float) and not isinstance(value, bool):
        if isinstance(value, int) or (math.isfinite(value) and value.is_integer()):
            if INT32_MIN <= value <= INT32_MAX:
                return int(value)
    elif (kind == "Boolean" and isinstance(value, bool)) or (kind == "String" and isinstance(value, str)):
        return value
    raise FmiValueError(f"{value!r} ({_python_kind(value)}) is not {describe(variable)}")


def _python_kind(value: Any) -> str:
    kinds = ((bool, "a boolean"), (int, "an integer"), (float, "a float"), (str, "a string"))
    return next((name for kind, name in kinds if isinstance(value, kind)), type(value).__name__)
