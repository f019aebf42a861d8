"""One run of a campaign from (master seed, run index) alone: its drawn values and its scenario.

Run ``i`` draws from ``numpy.random.default_rng([seed, i])``, in the order of
:meth:`Campaign.parameter_columns`, so run 42 is the same whether the campaign has 50 runs or 5000 and
whichever worker runs it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..system.description import Endpoint
from ..system.scenario import Scenario, Signal
from .campaign import NOISE_COMPONENT, NOISE_PARAMETERS, NOISE_SEED, Campaign, Quantity

NOISE_SEED_LIMIT = 2**31 - 1
"""Noise seeds are drawn from [0, NOISE_SEED_LIMIT): the plant's noise_seed is an FMI Integer."""


@dataclass(frozen=True)
class RunSpec:
    """One run: its index, the values it drew (by results-table column) and its complete scenario."""

    index: int
    values: dict[str, float | int]
    scenario: Scenario


def run_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of run ``index`` of a campaign with master seed ``seed``."""
    return np.random.default_rng([seed, index])


def draw(quantity: Quantity, rng: np.random.Generator, nominal: float | None = None) -> float:
    """One value; a relative quantity is ``nominal * (1 + x)``."""
    if quantity.kind == "fixed":
        x = quantity.a
    elif quantity.kind == "uniform":
        x = float(rng.uniform(quantity.a, quantity.b))
    else:
        x = float(rng.normal(quantity.a, quantity.b))
    return nominal * (1.0 + x) if quantity.relative else x


def nominal_values(campaign: Campaign, defaults: Callable[[Endpoint], float]) -> dict[str, float]:
    """Each relative parameter's nominal value by column: the base scenario's start value, else the FMU
    default that ``defaults(endpoint)`` returns."""
    found = {}
    for spec in campaign.parameters:
        if spec.quantity.relative:
            start = campaign.scenario.start_values.get(spec.target.component, {})
            name = spec.target.variable
            found[spec.column] = float(start[name]) if name in start else defaults(spec.target)
    return found


def sample_run(campaign: Campaign, index: int, nominals: dict[str, float]) -> RunSpec:
    """Run ``index``'s values and scenario; ``nominals`` from :func:`nominal_values`."""
    rng = run_rng(campaign.seed, index)
    values: dict[str, float | int] = {}
    starts: dict[str, dict[str, Any]] = {}
    for spec in campaign.parameters:
        values[spec.column] = draw(spec.quantity, rng, nominals.get(spec.column))
        starts.setdefault(spec.target.component, {})[spec.target.variable] = values[spec.column]
    if campaign.noise_std is not None:
        std = draw(campaign.noise_std, rng)
        noise = {name: std for name in NOISE_PARAMETERS} | {NOISE_SEED: int(rng.integers(NOISE_SEED_LIMIT))}
        values.update({f"{NOISE_COMPONENT}.{name}": value for name, value in noise.items()})
        starts.setdefault(NOISE_COMPONENT, {}).update(noise)
    scenario = campaign.scenario
    signals = {str(s.target): s for s in scenario.signals}
    for disturbance in campaign.disturbances:
        time_column, amplitude_column = disturbance.columns
        t, amplitude = draw(disturbance.time, rng), draw(disturbance.amplitude, rng)
        values[time_column], values[amplitude_column] = t, amplitude
        start = scenario.start_time
        times, levels = ((start, t), (0.0, amplitude)) if t > start else ((start,), (amplitude,))
        signals[str(disturbance.target)] = Signal(disturbance.target, times, levels)
    for component, component_values in starts.items():
        scenario = scenario.with_start_values(component, component_values)
    scenario = replace(scenario, name=f"{campaign.name}-run-{index:05d}", signals=tuple(signals.values()),
                       description=f"run {index} of campaign {campaign.name} (seed {campaign.seed}), "
                                   f"around {campaign.scenario.name}: {campaign.scenario.description}")
    return RunSpec(index, values, scenario)
