"""Output-error identification of plant parameters through the plant FMU (``scipy.optimize.least_squares``).

The model is the plant FMU itself, driven by the recorded PWM from the recorded initial angles, at rest
(:func:`initial_state`), with ideal encoders and tachometers (:data:`IDEAL_SENSORS`). The residuals are, per
signal, (simulated - measured) / sigma at the fit points (:func:`cosim.identify.plant_run.fit_points`: every
:data:`FIT_SPACING` seconds and wherever the PWM changes): the encoder angles, and the rotor speeds where they are
recorded and ``rotor_model = 1``. sigma is each signal's noise level, estimated from the recording
(:func:`noise_level`), so that the residuals are about 1 at the truth.

Parameters are fitted as multiples of a scale (their initial value, or a typical size where that is 0), within
the bounds the modelDescription declares. The Jacobian is by forward differences, its columns simulated in
parallel (:mod:`cosim.identify.pool`). The covariance is s^2 (J^T J)^-1 at the estimate, s^2 the residual
variance, with each signal's own s^2 (:func:`cosim.identify.statistics.covariance_of`); the intervals are
Student-t 95 % intervals.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import optimize

from ..system.scenario_check import closest
from .defaults import FIT_SPACING, MAX_EVALUATIONS
from .experiment import ANGLES, Experiment, ExperimentError
from .plant_run import PlantRun, PlantRunFailed, fit_points
from .pool import SimulationPool, pool_workers
from .statistics import FitParameter, FitResult, covariance_of

FIT_SUBSTEP = 0.005
"""s: the plant's RK4 substep during the fit (``max_substep``), unless the start values set one. Against the 1 ms
default, over the 60 s experiment, it changes the angles by less than 1e-10 rad with rotor_model = 0 and 1.1e-6 rad
with 1 (a thousandth of the encoder noise), and halves to thirds the time of a simulation (measured)."""
NOISE_PARAMETERS = ("noise_std_phi", "noise_std_psi", "tacho_noise")
"""The plant's sensor noise: the encoders' (rad) and the tachometers' (rpm), drawn from ``noise_seed``."""
IDEAL_SENSORS = {"encoder_counts": 0, **dict.fromkeys(NOISE_PARAMETERS, 0.0)}
"""The fit's model has ideal encoders and tachometers, whatever the start values say: the recording has the noise."""
REST_WINDOW = 1.0
"""s: the initial angles are the mean of the samples before the PWM first changes, at most this long."""
ANGLE_SIGNALS = {"phi_m": "phi", "psi_m": "psi"}
"""Measured signal: the plant output it is compared with (true angles, the model's encoders being ideal)."""
TYPICAL = {"rad": 0.1, "rad/s": 0.1}
"""The least scale of an angle or a rate (an initial angle near 0 moves by milliradians, not by its own size);
a parameter of another unit is scaled by its initial value, or by 1 where that is 0."""
DIFFERENCE_STEP = 1e-6
"""Forward-difference step in the scaled parameters (relative to the scale)."""
REWEIGHT_RATIO = 2.0
"""When the signals' residual RMS at the first estimate differ from their noise levels by ratios that differ
more than this (a model that fits one signal worse than its noise, a filtered tachometer whose noise the
recording hides), the fit starts again from that estimate with each signal weighted by its RMS: the maximum
likelihood estimate for unknown noise levels per signal."""
MIN_REWEIGHT = 1e-2
"""A reweighted signal's sigma is at least this share of its noise level (a noiseless tachometer's RMS is ~0)."""
FAILED_RESIDUAL = 1e3
"""Residual of every point for trial values the plant refuses: far worse than any fit, so the step is refused."""


class FitError(ExperimentError):
    """A fit that cannot be set up: a parameter the plant does not have, initial values it refuses, ..."""


def fit_parameters(names: list[str], variables: Mapping[str, Any],
                   start_values: Mapping[str, Any]) -> list[FitParameter]:
    """The parameters ``names`` of the plant (``variables``: its model variables by name); a :class:`FitError`
    names one that is not a Real parameter, is named twice, or starts outside its bounds."""
    found = []
    for name in names:
        if names.count(name) > 1:
            raise FitError(f"--params: {name!r} is named twice")
        variable = variables.get(name)
        if variable is None or variable.causality != "parameter":
            reals = [v.name for v in variables.values() if v.causality == "parameter" and v.type == "Real"]
            raise FitError(f"--params: the plant has no parameter {name!r}{closest(name, reals)}")
        if variable.type != "Real":
            raise FitError(f"--params: the plant's parameter {name!r} is an {variable.type}, not a Real")
        initial = float(start_values.get(name, float(variable.start)))
        low = -math.inf if variable.min is None else float(variable.min)
        high = math.inf if variable.max is None else float(variable.max)
        if not (math.isfinite(initial) and low <= initial <= high):
            raise FitError(f"--params: {name} starts at {initial!r}, outside its bounds [{low}, {high}]")
        unit = variable.unit or ""
        scale = max(abs(initial), TYPICAL.get(unit, 0.0)) or 1.0
        found.append(FitParameter(name, initial, low, high, unit, scale))
    return found


def noise_level(values: np.ndarray) -> float:
    """The noise standard deviation of a sampled signal: from the median absolute second difference (robust to
    the signal's own changes), at least the quantum's q / sqrt(12) and 1e-3 of the signal's spread."""
    second = np.diff(values, 2)
    from_noise = 1.4826 * float(np.median(np.abs(second - np.median(second)))) / math.sqrt(6.0)
    steps = np.abs(np.diff(values))
    steps = steps[steps > 1e-12 * max(float(np.max(np.abs(values))), 1e-300)]
    quantum = float(np.min(steps)) if steps.size else 0.0
    return max(from_noise, quantum / math.sqrt(12.0), 1e-3 * float(np.std(values)), 1e-12)


def initial_state(experiment: Experiment) -> dict[str, float]:
    """The plant's initial angles from the recording: the mean of the samples before the PWM first changes
    (at most :data:`REST_WINDOW`), at rest."""
    u = experiment.u
    changed = np.flatnonzero(np.any(u[1:] != u[:-1], axis=1))
    first_change = int(changed[0]) + 1 if changed.size else experiment.samples
    window = max(1, min(first_change, int(round(REST_WINDOW / experiment.period)) + 1))
    return {"phi_0": float(np.mean(experiment.columns["phi_m"][:window])), "dphi_0": 0.0,
            "psi_0": float(np.mean(experiment.columns["psi_m"][:window])), "dpsi_0": 0.0}


def fit_signals(experiment: Experiment, rotor_model: int) -> list[str]:
    """The measured signals the fit compares: the angles, and the recorded speeds with ``rotor_model = 1``."""
    return list(ANGLES) + (list(experiment.speeds) if rotor_model == 1 else [])


@dataclass
class _Problem:
    """The least-squares problem: scaled parameters theta = value / scale."""

    parameters: list[FitParameter]
    run: PlantRun
    pool: SimulationPool | None
    measured: np.ndarray
    sigma: np.ndarray
    evaluations: int = 0
    jacobians: int = 0
    best: tuple[float, np.ndarray] | None = None
    cache: dict[bytes, np.ndarray | str] = field(default_factory=dict)

    def values(self, theta: np.ndarray) -> dict[str, float]:
        return {p.name: float(t * p.scale) for p, t in zip(self.parameters, theta, strict=True)}

    def residuals_of(self, simulated: np.ndarray | str) -> np.ndarray:
        if isinstance(simulated, str):
            return np.full(self.measured.size, FAILED_RESIDUAL)
        return ((simulated - self.measured) / self.sigma).ravel(order="F")

    def simulate(self, theta: np.ndarray) -> np.ndarray | str:
        """The outputs at ``theta`` (or the reason the plant refused), remembered for the last few."""
        key = theta.tobytes()
        if key not in self.cache:
            self.cache[key] = self.trial(theta)
            while len(self.cache) > 4:
                self.cache.pop(next(iter(self.cache)))
        return self.cache[key]

    def trial(self, theta: np.ndarray) -> np.ndarray | str:
        """The outputs at ``theta`` (or the reason the plant refused), simulated here and not remembered."""
        self.evaluations += 1
        try:
            return self.run.simulate(self.values(theta))
        except PlantRunFailed as error:
            return str(error)

    def fun(self, theta: np.ndarray) -> np.ndarray:
        r = self.residuals_of(self.simulate(theta))
        cost = float(r @ r)
        if self.best is None or cost < self.best[0]:
            self.best = (cost, theta.copy())
        return r

    def jac(self, theta: np.ndarray) -> np.ndarray:
        """Forward differences, away from an upper bound that is too near; the columns are simulated on the
        pool's workers and here at once."""
        self.jacobians += 1
        base = self.fun(theta)
        steps = []
        for i, p in enumerate(self.parameters):
            step = DIFFERENCE_STEP * max(1.0, abs(theta[i]))
            if theta[i] + step > p.high / p.scale:
                step = -step
            steps.append(step)
        trials = []
        for i, step in enumerate(steps):
            shifted = theta.copy()
            shifted[i] += step
            trials.append(shifted)
        results: list[Any] = [None] * len(trials)
        futures = {}
        if self.pool is not None:
            for i in range(1, len(trials)):
                futures[i] = self.pool.submit(self.values(trials[i]))
                self.evaluations += 1
        for i in range(len(trials)):
            if i not in futures:
                results[i] = self.trial(trials[i])
        for i, future in futures.items():
            try:
                results[i] = future.result()
            except BrokenProcessPool:  # a worker died: the rest of the fit runs here
                self.pool = None
                self.evaluations -= 1
                results[i] = self.trial(trials[i])
        columns = []
        for i, (step, result) in enumerate(zip(steps, results, strict=True)):
            if isinstance(result, str):  # the plant refuses the step: the other side, if it can
                trials[i][i] = theta[i] - step
                step, result = -step, self.simulate(trials[i])
            if isinstance(result, str):
                raise FitError(f"the plant refuses {self.parameters[i].name} = "
                               f"{trials[i][i] * self.parameters[i].scale!r} near the estimate: {result}")
            columns.append((self.residuals_of(result) - base) / step)
        return np.column_stack(columns)


def identify(experiment: Experiment, fmu: Path, names: list[str], rotor_model: int = 0,
             start_values: Mapping[str, Any] | None = None, spacing: float = FIT_SPACING,
             workers: int | None = None, max_evaluations: int = MAX_EVALUATIONS) -> FitResult:
    """Fit the plant parameters ``names`` to ``experiment`` through the plant FMU ``fmu``; ``start_values``
    are the plant's other settings and the initial values (else the FMU's defaults)."""
    started = time.perf_counter()
    start_values = dict(start_values or {})
    signals = fit_signals(experiment, rotor_model)
    outputs = [ANGLE_SIGNALS.get(name, name) for name in signals]
    every = max(1, int(round(spacing / experiment.period)))
    points = fit_points(experiment.u, every)
    base = {**start_values, "rotor_model": rotor_model, **IDEAL_SENSORS}
    base.setdefault("max_substep", FIT_SUBSTEP)
    for name, value in initial_state(experiment).items():
        base.setdefault(name, value)
    measured = np.column_stack([experiment.columns[name][points] for name in signals])
    sigma = np.array([noise_level(experiment.columns[name]) for name in signals])
    noise_levels = dict(zip(signals, map(float, sigma), strict=True))
    run = PlantRun(fmu, experiment.u, experiment.time, outputs, base, points)
    pool = None
    try:
        parameters = fit_parameters(names, run.variables, base)
        count = pool_workers(len(parameters), workers)
        pool = SimulationPool(count, fmu, experiment.u, experiment.time, outputs, base, points) if count else None
        problem = _Problem(parameters, run, pool, measured, sigma)
        theta0 = np.array([p.initial / p.scale for p in parameters])
        initial_simulated = problem.simulate(theta0)
        if isinstance(initial_simulated, str):
            raise FitError(f"the plant refuses the initial values: {initial_simulated}")
        lower = np.array([p.low / p.scale for p in parameters])
        upper = np.array([p.high / p.scale for p in parameters])
        theta, notes = theta0, []
        for attempt in range(2):
            problem.best = None
            solution = optimize.least_squares(problem.fun, theta, jac=problem.jac, bounds=(lower, upper),
                                              method="trf", x_scale=1.0, max_nfev=max_evaluations,
                                              ftol=1e-10, xtol=1e-10, gtol=1e-10)
            theta = solution.x
            if problem.best is not None and problem.best[0] < 2.0 * solution.cost * (1 - 1e-12):
                theta = problem.best[1]  # a best point the solver did not return (a non-converged fit)
            simulated = problem.simulate(theta)
            if isinstance(simulated, str):
                raise FitError(f"the plant refuses the estimate: {simulated}")
            rms = np.sqrt(np.mean((simulated - measured) ** 2, axis=0))
            ratio = rms / problem.sigma
            if attempt or solution.status <= 0 or not ratio.max() > REWEIGHT_RATIO * ratio.min():
                break
            notes.append("the signals were weighted again by their RMS at the first estimate, whose ratios to "
                         "the recording's noise levels differed more than " + f"{REWEIGHT_RATIO:g}-fold ("
                         + ", ".join(f"{name} {q:.3g}" for name, q in zip(signals, ratio, strict=True)) + ")")
            problem.sigma = np.maximum(rms, MIN_REWEIGHT * problem.sigma)
        J = solution.jac if np.array_equal(theta, solution.x) else problem.jac(theta)
        r = problem.residuals_of(simulated)
        sigma = problem.sigma
    finally:
        if pool is not None:
            pool.close()
        run.close()
    dof = r.size - len(parameters)
    scale = np.array([p.scale for p in parameters])
    covariance, variances = covariance_of(J, r, len(signals))
    covariance *= np.outer(scale, scale)
    values = theta * scale
    at_bound = [p.name for p, v in zip(parameters, values, strict=True)
                if (math.isfinite(p.low) and v <= p.low + 1e-9 * p.scale)
                or (math.isfinite(p.high) and v >= p.high - 1e-9 * p.scale)]
    if rotor_model == 0 and experiment.speeds:
        notes.append("the recorded rotor speeds are not compared: with rotor_model = 0 the plant has no speed "
                     "dynamics (use --rotor-model 1)")
    return FitResult(
        parameters=parameters, values=values, covariance=covariance,
        residual_variance=dict(zip(signals, map(float, variances), strict=True)), dof=dof,
        converged=solution.status > 0, message=solution.message, evaluations=problem.evaluations,
        jacobians=problem.jacobians, seconds=time.perf_counter() - started, signals=signals,
        sigma=dict(zip(signals, map(float, sigma), strict=True)), points=points, measured=measured,
        simulated=simulated, initial_simulated=initial_simulated,
        start_values={k: v for k, v in base.items() if k not in names}, at_bound=at_bound, notes=notes,
        noise_levels=noise_levels)
