"""The vendor's static rotor characteristic: normalised PWM u in [-1, 1] to thrust in N.

Both directions are piecewise-linear interpolations of the same monotonic table, so the inverse of the
forward map is exact on the table's range.
"""

from __future__ import annotations

import bisect
import csv
from dataclasses import dataclass
from pathlib import Path

from .parameters import DATA_DIR

THRUST_FILE = DATA_DIR / "thrust_characteristics.csv"


@dataclass(frozen=True)
class ThrustTable:
    """One rotor's characteristic: PWM points ``u`` (1) and thrusts ``force`` (N), both increasing."""

    u: tuple[float, ...]
    force: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.u) != len(self.force) or len(self.u) < 2:
            raise ValueError("a thrust table needs at least two (u, force) points")
        for name, column in (("u", self.u), ("force", self.force)):
            if any(b <= a for a, b in zip(column, column[1:], strict=False)):
                raise ValueError(f"thrust table column {name!r} must be strictly increasing")

    @property
    def force_min(self) -> float:
        """Thrust at the lowest PWM (N)."""
        return self.force[0]

    @property
    def force_max(self) -> float:
        """Thrust at the highest PWM (N)."""
        return self.force[-1]

    def force_at(self, u: float) -> float:
        """Thrust (N) at PWM ``u``, which saturates at the table's ends."""
        return _interpolate(self.u, self.force, u)

    def pwm_for(self, force: float) -> float:
        """PWM that gives ``force`` (N); saturates at the table's ends."""
        return _interpolate(self.force, self.u, force)


def _interpolate(xs: tuple[float, ...], ys: tuple[float, ...], x: float) -> float:
    """Piecewise-linear interpolation, held constant beyond the ends."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect.bisect_right(xs, x) - 1
    x0, x1 = xs[i], xs[i + 1]
    return ys[i] + (ys[i + 1] - ys[i]) * (x - x0) / (x1 - x0)


@dataclass(frozen=True)
class RotorCharacteristics:
    """Both rotors: the main rotor drives the pitch (F_psi), the tail rotor the azimuth (F_phi)."""

    main: ThrustTable
    tail: ThrustTable


def load_thrust_tables(path: Path = THRUST_FILE) -> RotorCharacteristics:
    """Read the vendor table: columns u, force_main_N, force_tail_N (comment lines start with '#')."""
    with open(path, newline="") as stream:
        rows = list(csv.DictReader(line for line in stream if not line.startswith("#")))
    u = tuple(float(r["u"]) for r in rows)
    return RotorCharacteristics(
        main=ThrustTable(u, tuple(float(r["force_main_N"]) for r in rows)),
        tail=ThrustTable(u, tuple(float(r["force_tail_N"]) for r in rows)),
    )


VENDOR_TABLES = load_thrust_tables()
"""The packaged vendor characteristic, loaded once at import."""
