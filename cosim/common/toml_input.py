"""Reading the project's TOML inputs (system description, scenarios, campaigns) and checking the values they
share; every problem is a :class:`~cosim.common.errors.ConfigError` naming the file and the key."""

import math
import re
import tomllib
from pathlib import Path
from typing import Any

from .errors import ConfigError

NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
"""Scenario and campaign names: they name results folders and archive entries, so no path can hide in one."""
NAME_RULE = "1 to 100 letters, digits, '_', '.' or '-', not starting with '.' or '-'"


def finite_number(value: Any, key: str, where: str) -> float:
    """``value`` as a float; a ConfigError naming ``key`` unless it is a finite int or float (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where}: key {key!r} must be a finite number, got {value!r}")
    return float(value)


def safe_name(data: dict[str, Any], where: str, default: str) -> str:
    """The table's ``name`` key (``default``, the file's stem, if absent); a ConfigError unless it is a
    string of :data:`NAME_PATTERN`, since it becomes a folder name."""
    value = data.get("name", default)
    if not (isinstance(value, str) and NAME_PATTERN.fullmatch(value)):
        origin = "" if "name" in data else " (the file's name, as no 'name' is set)"
        raise ConfigError(f"{where}: key 'name'{origin} must be {NAME_RULE} (it names the results folder), "
                          f"got {value!r}")
    return value


def read_toml(path: Path) -> dict[str, Any]:
    """A TOML file's table; a ConfigError naming the file if it cannot be read, is not UTF-8 or not TOML."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8"))
    except OSError as error:
        raise ConfigError(f"{path.name}: cannot read it: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path.name}: not valid UTF-8: byte {error.object[error.start]:#04x} at offset "
                          f"{error.start}") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path.name}: not valid TOML: {error}") from None
