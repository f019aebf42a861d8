"""FMI 2.0 unit definitions for every unit the FMUs use, as SI base-unit exponents."""

from __future__ import annotations

UNIT_EXPONENTS: dict[str, dict[str, int]] = {
    "1": {},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "rad2": {"rad": 2},
    "(rad/s)2": {"rad": 2, "s": -2},
    "(N.m)2": {"kg": 2, "m": 4, "s": -4},
    "rad/s2/s": {"rad": 1, "s": -3},
}
"""Unit name to exponents of the FMI base units (kg, m, s, A, K, mol, cd, rad)."""
