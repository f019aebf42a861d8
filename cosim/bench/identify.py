"""The identification benchmark: the default fit of a 60 s experiment, timed, with its recovery errors.

``tras-cosim bench --identify`` records the default experiment (60 s at
1 ms) from a plant the fit does not know (:data:`TRUTH`: c_phi x1.3, c_psi x0.85, k_phi x1.15, 4096-count encoders,
1 mrad of encoder noise), fits the default parameters with the default settings, and prints the fit's wall-clock
time against the 60 s target, the evaluations, and each estimate's error and whether its 95 % interval holds the
truth. With ``--rotor-model 1`` it does the same on the rig's rotors with tachometers, K_main and K_tail off by 20 %
(their target is the error alone: the plant's tachometers are noiseless).
"""

from __future__ import annotations

from pathlib import Path

from fmu_plant.model.parameters import DEFAULTS, ROTOR_DEFAULTS

from ..identify.defaults import DEFAULT_PARAMETERS
from ..identify.fit import identify
from ..identify.plant_run import plant_fmu_path
from ..identify.synthetic import record

_P = DEFAULTS.plant
TRUTH = {"c_phi": 1.3 * _P.c_phi, "c_psi": 0.85 * _P.c_psi, "k_phi": 1.15 * _P.k_phi}
"""The plant the fit does not know: the paper's Table 1 changed as the identification's target says."""
ROTOR_TRUTH = {"K_main": 1.2 * ROTOR_DEFAULTS.K_main, "K_tail": 0.8 * ROTOR_DEFAULTS.K_tail}
SENSORS = {"encoder_counts": 4096, "noise_std_phi": 1e-3, "noise_std_psi": 1e-3}
TARGET_SECONDS = 60.0
DURATION, PERIOD = 60.0, 1e-3


def run_identify_benchmark(fmu_dir: Path | None = None, rotor_model: int = 0, seed: int = 1) -> int:
    """Record, fit, print; 0 if the fit met the time target and every truth lies within 3 % (5 % for the rotor
    gains) and within its interval."""
    fmu = plant_fmu_path(fmu_dir)
    truth = dict(TRUTH) | (ROTOR_TRUTH if rotor_model else {})
    start = {**truth, **SENSORS, "noise_seed": seed, "rotor_model": rotor_model}
    experiment, _ = record(fmu, DURATION, PERIOD, seed, start)
    names = list(DEFAULT_PARAMETERS) + (list(ROTOR_TRUTH) if rotor_model else [])
    result = identify(experiment, fmu, names, rotor_model)
    met = result.seconds <= TARGET_SECONDS
    print(f"fit of a {DURATION:g} s experiment at {PERIOD * 1e3:g} ms ({experiment.samples} samples, "
          f"rotor_model = {rotor_model}, {len(names)} parameters): {result.seconds:.1f} s "
          f"(target <= {TARGET_SECONDS:g} s: {'met' if met else 'NOT met'}), {result.evaluations} simulations, "
          f"{result.jacobians} Jacobians, {'converged' if result.converged else 'NOT converged'}")
    for p, value, (low, high) in zip(result.parameters, result.values, result.intervals, strict=True):
        error = value / truth[p.name] - 1.0
        rotor = p.name in ROTOR_TRUTH
        inside = low <= truth[p.name] <= high
        met = met and abs(error) <= (0.05 if rotor else 0.03) and (inside or rotor)
        print(f"  {p.name}: {value:.6g} against {truth[p.name]:.6g}: error {100 * error:+.4f} % (limit "
              f"{5 if rotor else 3} %), truth {'inside' if inside else 'OUTSIDE'} [{low:.8g}, {high:.8g}]"
              + (" (not a target: the plant's tachometers are noiseless, so this interval covers only the "
                 "difference of the fit's RK4 substep)" if rotor else ""))
    return 0 if met else 1

