"""``tras-cosim experiment ident`` and ``tras-cosim identify``: what the two commands do, from plain arguments
(``cosim.cli`` parses them).

Every check (arguments, start values, the experiment's data, the parameter names) runs before any output file
is made, and every file is written whole or not at all; a problem is one line on stderr (``cosim.cli.main``).
"""

from __future__ import annotations

import math
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import read_model_description

from ..common.errors import ConfigError
from ..system.scenario import SCENARIO_DIR, Scenario, load_scenario, load_start_values, read_named_toml
from ..system.scenario_check import check_scenario
from .defaults import (
    DEFAULT_IDENTIFY_DIR,
    DEFAULT_PARAMETERS,
    FIT_SPACING,
    MAX_EVALUATIONS,
    MISFIT_ADVICE,
    NOT_CONVERGED,
)
from .excitation import MIN_DURATION, SAFE
from .experiment import MAX_PERIOD, MIN_PERIOD, read_experiment, write_csv_atomically, write_experiment
from .fit import NOISE_PARAMETERS, identify
from .plant_run import plant_fmu_path
from .report import IDENTIFIED, write_outputs
from .synthetic import record

PLANT = "plant"


def plant_start_values(reference: str | None, fmu: Path) -> dict[str, Any]:
    """The plant's start values from a built-in scenario, a scenario file or a file of ``[start_values]``
    tables (``identified.toml``), checked against the plant FMU's variables."""
    if reference is None:
        return {}
    path, data = read_named_toml(reference, SCENARIO_DIR, "scenario")
    tables = load_scenario(path).start_values if "stop_time" in data else load_start_values(path)
    if PLANT not in tables:
        raise ConfigError(f"{path.name}: has no [start_values.{PLANT}] table")
    values = dict(tables[PLANT])
    variables = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    check_scenario(Scenario(path.name, "", 1.0, start_values={PLANT: values}), {PLANT: variables})
    return values


def _number_in(value: float, low: float, high: float, flag: str, unit: str) -> float:
    if not (math.isfinite(value) and low <= value <= high):
        raise ConfigError(f"{flag} must be from {low:g} to {high:g} {unit}, got {value!r}")
    return value


def experiment_ident(out: Path, start_values: str | None = None, duration: float = 60.0,
                     sample_period: float = 0.001, seed: int = 1, fmu_dir: Path | None = None) -> int:
    """Write ``out/excitation.csv`` (the PWM to play on a rig) and ``out/experiment.csv`` (the plant FMU's
    response); ``duration`` and ``sample_period`` in s; 0 when written."""
    fmu = plant_fmu_path(fmu_dir)
    duration = _number_in(duration, MIN_DURATION, 3600.0, "--duration", "s")
    period = _number_in(sample_period, MIN_PERIOD, MAX_PERIOD, "--sample-period", "s")
    if seed < 0:
        raise ConfigError(f"--seed must not be negative, got {seed}")
    values = plant_start_values(start_values, fmu)
    if any(values.get(name, 0.0) for name in NOISE_PARAMETERS):
        values.setdefault("noise_seed", seed)
    experiment, scale = record(fmu, duration, period, seed, values)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_csv_atomically(out / "excitation.csv", ["time", "u_main", "u_tail"],
                             np.column_stack([experiment.columns[name] for name in ("time", "u_main", "u_tail")]))
        write_experiment(out / "experiment.csv", experiment)
    except OSError as error:
        raise ConfigError(f"{out}: cannot write: {error.strerror or error}") from None
    print(f"excitation: {out / 'excitation.csv'} ({experiment.samples} samples at {period * 1e3:g} ms, "
          f"{duration:g} s{'' if scale == 1.0 else f', steps and pulses at {scale:.2f} of their size'})")
    print("safe ranges kept: " + ", ".join(f"{name} {r}" for name, r in SAFE.items()))
    print(f"the plant's response: {out / 'experiment.csv'}")
    rotors = " --rotor-model 1" if values.get("rotor_model") == 1 else ""
    print(f"identify with: tras-cosim identify {shlex.quote(str(out / 'experiment.csv'))}{rotors}")
    return 0


def identify_experiment(experiment_file: Path, params: str = ",".join(DEFAULT_PARAMETERS),
                        rotor_model: int | None = None, out: Path | None = None, start_values: str | None = None,
                        spacing: float = FIT_SPACING, workers: int | None = None,
                        max_evaluations: int = MAX_EVALUATIONS, fmu_dir: Path | None = None) -> int:
    """Fit the plant parameters ``params`` (names separated by commas) to the recording ``experiment_file``
    and write ``identified.toml``, ``report.md`` and the figures into ``out``; ``spacing`` in s between compared
    samples where the PWM holds (0: every sample). 0 when the fit converged, 1 when it did not (the best
    estimate is written, marked so)."""
    fmu = plant_fmu_path(fmu_dir)
    experiment = read_experiment(Path(experiment_file))
    names = [name.strip() for name in params.split(",")]
    if not all(names):
        raise ConfigError(f"--params: an empty name in {params!r} (give names separated by commas)")
    if spacing < 0 or not math.isfinite(spacing):
        raise ConfigError(f"--spacing must be 0 (every sample) or a positive time in s, got {spacing!r}")
    if max_evaluations < 1:
        raise ConfigError(f"--max-evaluations must be at least 1, got {max_evaluations}")
    values = plant_start_values(start_values, fmu)
    rotor_model = int(values.get("rotor_model", 0)) if rotor_model is None else rotor_model
    out = Path(out) if out else DEFAULT_IDENTIFY_DIR / Path(experiment_file).stem
    result = identify(experiment, fmu, names, rotor_model, values, spacing, workers, max_evaluations)
    try:
        written = write_outputs(result, out, Path(experiment_file).name, rotor_model, experiment.time,
                                experiment.period)
    except OSError as error:
        raise ConfigError(f"{out}: cannot write: {error.strerror or error}") from None
    for p, value, (low, high) in zip(result.parameters, result.values, result.intervals, strict=True):
        print(f"{p.name} = {value:.6g} {p.unit} (95 % interval [{low:.6g}, {high:.6g}])")
    print(f"fit: {'converged' if result.converged else NOT_CONVERGED} after {result.evaluations} simulations in "
          f"{result.seconds:.1f} s; " + ", ".join(f"RMS {s} {v:.3g}" for s, v in result.rms().items()))
    for problem in result.poorly_excited():
        print(f"poorly excited: {problem}")
    misfits = result.misfits()
    for misfit in misfits:
        print(f"the model does not fit {misfit}")
    if misfits:
        print(MISFIT_ADVICE)
    print(f"written: {', '.join(str(p) for p in written)}")
    print(f"validate the controller on the fitted plant: tras-cosim run robust-rig --start-values "
          f"{shlex.quote(str(out / IDENTIFIED))}")
    if not result.converged:
        print(f"tras-cosim: identify: the fit did not converge ({result.message}); the best estimate is "
              f"written, marked {NOT_CONVERGED}", file=sys.stderr)
        return 1
    return 0
