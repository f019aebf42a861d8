"""The one error type for malformed system descriptions, scenarios and campaigns, and the checks they share."""

import math
from typing import Any


class ConfigError(ValueError):
    """A malformed TOML input; ``str()`` is one line that names the file and the offending key."""


def finite_number(value: Any, key: str, where: str) -> float:
    """``value`` as a float; a ConfigError naming ``key`` unless it is a finite int or float (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where}: key {key!r} must be a finite number, got {value!r}")
    return float(value)
