"""The plant FMU's own response to the excitation, recorded as an experiment (what a rig would record).

The plant runs with its start values (the encoders, noise and any parameter a scenario sets), from rest at
its rest pitch, stepped at the sample period with the FMU's own ``max_substep``; the experiment holds its
encoder readings and tachometer speeds at every sample.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .excitation import SAFE, design, excursions
from .experiment import Experiment, ExperimentError, check_experiment
from .plant_run import PlantRun

RECORDED = ("phi_m", "psi_m", "omega_main", "omega_tail")
TRUE_ANGLES = ("phi", "psi")
SHRINK = 0.8
"""Factor on the steps and pulses when a response leaves the safe ranges; tried up to :data:`ATTEMPTS` times."""
ATTEMPTS = 4


def record(fmu: Path, duration: float, period: float, seed: int,
           start_values: Mapping[str, Any] | None = None) -> tuple[Experiment, float]:
    """The experiment and the scale of its steps and pulses (1, or smaller where the plant of these start
    values would leave :data:`~cosim.identify.excitation.SAFE`); an ExperimentError if even the smallest does."""
    scale, problems = 1.0, []
    for _ in range(ATTEMPTS):
        time, u = design(duration, period, seed, scale)
        with PlantRun(fmu, u, time, RECORDED + TRUE_ANGLES, start_values) as run:
            rows = run.simulate()
        problems = excursions({name: rows[:, len(RECORDED) + i] for i, name in enumerate(TRUE_ANGLES)}, time)
        problems += excursions({"u_main": u[:, 0], "u_tail": u[:, 1]}, time)
        if not problems:
            columns = {"time": time, "u_main": u[:, 0], "u_tail": u[:, 1]}
            columns.update({name: rows[:, i] for i, name in enumerate(RECORDED)})
            return check_experiment(columns, "experiment"), scale
        scale *= SHRINK
    raise ExperimentError(f"the excitation leaves the safe ranges on this plant even at {scale / SHRINK:.2f} of its "
                          f"size: {problems[0]} (the ranges: "
                          + ", ".join(f"{name} {r}" for name, r in SAFE.items()) + ")")


def speeds_of(experiment: Experiment, keep: bool) -> Experiment:
    """The experiment with its tachometer columns (``keep``) or without them."""
    if keep:
        return experiment
    columns = {k: v for k, v in experiment.columns.items() if not k.startswith("omega_")}
    return Experiment(columns, experiment.period, experiment.source)

