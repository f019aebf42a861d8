"""The remembered-segment table lookups give the very doubles of a fresh search, whatever the argument does."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmu_plant.model.parameters import ROTOR_DEFAULTS
from fmu_plant.model.rotor import RotorDynamics
from fmu_plant.model.thrust import VENDOR_TABLES, Interpolant, _interpolate


def _arguments(xs: tuple[float, ...], seed: int) -> list[float]:
    """A slow walk across the whole table and beyond (mostly on one segment from one call to the next), the
    nodes themselves, jumps, the ends, infinities and NaN."""
    rng = np.random.default_rng(seed)
    span = xs[-1] - xs[0]
    walk = xs[0] - 0.1 * span + np.cumsum(rng.normal(0.0, 0.002 * span, 4000)) + np.linspace(0.0, 1.2 * span, 4000)
    jumps = rng.uniform(xs[0] - 0.2 * span, xs[-1] + 0.2 * span, 500)
    special = [*xs, *xs[::-1], *(x for x in xs for _ in range(3)), -0.0, 0.0, math.inf, -math.inf, math.nan,
               xs[0], xs[-1]]  # each node also thrice in a row: a PWM held at a node, 0 before activation
    return [float(x) for x in (*walk, *special, *jumps, *special)]


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or np.float64(a).view(np.uint64) == np.float64(b).view(np.uint64)


@pytest.mark.parametrize("rotor", ["main", "tail"])
@pytest.mark.parametrize(("x_column", "y_column"), [("u", "force"), ("u", "speed"), ("force", "u"),
                                                    ("force", "speed"), ("speed", "u"), ("speed", "force")])
def test_an_interpolant_gives_the_doubles_of_a_fresh_lookup(rotor: str, x_column: str, y_column: str) -> None:
    table = getattr(VENDOR_TABLES, rotor)
    xs, ys = getattr(table, x_column), getattr(table, y_column)
    lookup = Interpolant(xs, ys)
    arguments = _arguments(xs, seed=len(x_column) + 7 * len(y_column))
    assert all(_same(lookup(x), _interpolate(xs, ys, x)) for x in arguments)


@pytest.mark.parametrize("rotor", ["main", "tail"])
def test_a_rotors_thrust_on_its_last_segment_is_that_of_a_fresh_lookup(rotor: str) -> None:
    table, K = getattr(VENDOR_TABLES, rotor), getattr(ROTOR_DEFAULTS, f"K_{rotor}")
    dynamics = RotorDynamics(table, K, 0.9)
    for w in _arguments(table.speed, seed=3):
        fresh = RotorDynamics(table, K, 0.9)  # nothing remembered
        assert dynamics.segment_at(w) == fresh.segment_at(w)  # as the plant's RK4 stages leave it
        assert _same(dynamics.thrust(w), fresh.rate_and_thrust(0.0, w)[1])
        assert _same(dynamics.thrust(w * (1.0 + 1e-9)), fresh.rate_and_thrust(0.0, w * (1.0 + 1e-9))[1])
