"""``tras-cosim experiment ident`` and ``tras-cosim identify``: the command line of the identification.

Every check (arguments, start values, the experiment's data, the parameter names) runs before any output file
is made, and every file is written whole or not at all; a problem is one line on stderr (``cosim.cli.main``).
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import read_model_description

from ..config_errors import ConfigError
from ..scenario import SCENARIO_DIR, Scenario, load_scenario, load_start_values, read_named_toml
from ..scenario_check import check_scenario
from .excitation import MIN_DURATION, SAFE
from .experiment import MAX_PERIOD, MIN_PERIOD, read_experiment, write_csv_atomically, write_experiment
from .fit import DEFAULT_PARAMETERS, FIT_SPACING, MAX_EVALUATIONS, identify
from .plant_run import plant_fmu_path
from .report import IDENTIFIED, NOT_CONVERGED, write_outputs
from .synthetic import record

PLANT = "plant"
DEFAULT_EXPERIMENT_DIR = Path("results") / "experiment-ident"
DEFAULT_IDENTIFY_DIR = Path("results") / "identify"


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


def cmd_experiment_ident(args: argparse.Namespace) -> int:
    fmu = plant_fmu_path(args.fmu_dir)
    duration = _number_in(args.duration, MIN_DURATION, 3600.0, "--duration", "s")
    period = _number_in(args.sample_period, MIN_PERIOD, MAX_PERIOD, "--sample-period", "s")
    if args.seed < 0:
        raise ConfigError(f"--seed must not be negative, got {args.seed}")
    values = plant_start_values(args.start_values, fmu)
    if values.get("noise_std_phi", 0.0) or values.get("noise_std_psi", 0.0):
        values.setdefault("noise_seed", args.seed)
    experiment, scale = record(fmu, duration, period, args.seed, values)
    out = Path(args.out)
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


def cmd_identify(args: argparse.Namespace) -> int:
    fmu = plant_fmu_path(args.fmu_dir)
    experiment = read_experiment(Path(args.experiment))
    names = [name.strip() for name in args.params.split(",")]
    if not all(names):
        raise ConfigError(f"--params: an empty name in {args.params!r} (give names separated by commas)")
    if args.spacing < 0 or not math.isfinite(args.spacing):
        raise ConfigError(f"--spacing must be 0 (every sample) or a positive time in s, got {args.spacing!r}")
    if args.max_evaluations < 1:
        raise ConfigError(f"--max-evaluations must be at least 1, got {args.max_evaluations}")
    values = plant_start_values(args.start_values, fmu)
    rotor_model = int(values.get("rotor_model", 0)) if args.rotor_model is None else args.rotor_model
    out = Path(args.out) if args.out else DEFAULT_IDENTIFY_DIR / Path(args.experiment).stem
    result = identify(experiment, fmu, names, rotor_model, values, args.spacing, args.workers,
                      args.max_evaluations)
    try:
        written = write_outputs(result, out, Path(args.experiment).name, rotor_model, experiment.time,
                                experiment.period)
    except OSError as error:
        raise ConfigError(f"{out}: cannot write: {error.strerror or error}") from None
    for p, value, (low, high) in zip(result.parameters, result.values, result.intervals, strict=True):
        print(f"{p.name} = {value:.6g} {p.unit} (95 % interval [{low:.6g}, {high:.6g}])")
    print(f"fit: {'converged' if result.converged else NOT_CONVERGED} after {result.evaluations} simulations in "
          f"{result.seconds:.1f} s; " + ", ".join(f"RMS {s} {v:.3g}" for s, v in result.rms().items()))
    for problem in result.poorly_excited():
        print(f"poorly excited: {problem}")
    print(f"written: {', '.join(str(p) for p in written)}")
    print(f"validate the controller on the fitted plant: tras-cosim run robust-rig --start-values "
          f"{shlex.quote(str(out / IDENTIFIED))}")
    if not result.converged:
        print(f"tras-cosim: identify: the fit did not converge ({result.message}); the best estimate is "
              f"written, marked {NOT_CONVERGED}", file=sys.stderr)
        return 1
    return 0


def add_parsers(sub: Any, fmu_dir_help: str) -> None:
    """Register ``experiment ident`` and ``identify`` on the command line's subparsers."""
    p = sub.add_parser("experiment", help="design and simulate an identification experiment ('experiment ident')")
    kinds = p.add_subparsers(dest="kind", metavar="KIND", required=True)
    q = kinds.add_parser("ident", help="the excitation to play on a rig, and the plant FMU's response to it",
                         description="Write DIR/excitation.csv (time,u_main,u_tail: the PWM profile to play on the "
                                     "rig) and DIR/experiment.csv (the plant FMU's response, in the experiment "
                                     "format). Safe ranges kept: " + ", ".join(f"{n} {r}" for n, r in SAFE.items()))
    q.add_argument("--out", type=Path, default=DEFAULT_EXPERIMENT_DIR,
                   help=f"folder (default: {DEFAULT_EXPERIMENT_DIR})")
    q.add_argument("--start-values", default=None, metavar="SCENARIO",
                   help="the plant's start values: a scenario (built-in name or file) or an identified.toml")
    q.add_argument("--duration", type=float, default=60.0, help="s (default 60)")
    q.add_argument("--sample-period", type=float, default=0.001, help="s, 0.001 to 0.02 (default 0.001)")
    q.add_argument("--seed", type=int, default=1, help="seed of the steps' and pulses' levels and times (default 1)")
    q.add_argument("--fmu-dir", type=Path, default=None, help=fmu_dir_help)
    q.set_defaults(handler=cmd_experiment_ident)

    p = sub.add_parser("identify", help="fit plant parameters to an experiment through the plant FMU",
                       description="Output-error least squares through the plant FMU: writes identified.toml, "
                                   "report.md and the figures into --out.")
    p.add_argument("experiment", metavar="EXPERIMENT.csv", help="the recording, in the experiment format (README)")
    p.add_argument("--params", default=",".join(DEFAULT_PARAMETERS),
                   help="Real parameters of the plant to fit, separated by commas "
                        f"(default {','.join(DEFAULT_PARAMETERS)})")
    p.add_argument("--rotor-model", type=int, choices=(0, 1), default=None,
                   help="the plant's rotor model; with 1 the recorded rotor speeds are fitted too (default: the "
                        "start values', else 0)")
    p.add_argument("--out", type=Path, default=None, help="folder (default: results/identify/EXPERIMENT)")
    p.add_argument("--start-values", default=None, metavar="SCENARIO",
                   help="the plant's other settings and initial values: a scenario or an identified.toml")
    p.add_argument("--spacing", type=float, default=FIT_SPACING,
                   help="s between compared samples where the PWM holds; 0 compares every sample "
                        f"(default {FIT_SPACING})")
    p.add_argument("--workers", type=int, default=None, help="worker processes for the Jacobian (default: the cores)")
    p.add_argument("--max-evaluations", type=int, default=MAX_EVALUATIONS,
                   help="the solver's evaluations at most, its Jacobians not counted; a fit that needs more is "
                        f"written, marked {NOT_CONVERGED} (default {MAX_EVALUATIONS})")
    p.add_argument("--fmu-dir", type=Path, default=None, help=fmu_dir_help)
    p.set_defaults(handler=cmd_identify)

