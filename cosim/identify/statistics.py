"""The statistics of a fit: estimates, covariance, intervals, correlations, and what the experiment leaves open."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats

CORRELATION_LIMIT = 0.95
"""A pair correlated beyond this is poorly separated by the experiment."""
MISFIT_RATIO = 5.0
"""A signal whose RMS at the estimate is more than this many times the recording's noise level is not fitted by
the model (a parameter left out of the fit, or given a wrong start value)."""


@dataclass(frozen=True)
class FitParameter:
    """One fitted plant parameter: its initial value, bounds and unit from the modelDescription."""

    name: str
    initial: float
    low: float
    high: float
    unit: str
    scale: float


@dataclass
class FitResult:
    """What a fit found; ``values`` are the estimates, ``covariance`` in the parameters' units."""

    parameters: list[FitParameter]
    values: np.ndarray
    covariance: np.ndarray
    residual_variance: dict[str, float]
    """Per signal, the variance of its weighted residuals (about 1 where its weight is its noise level)."""
    dof: int
    converged: bool
    message: str
    evaluations: int
    jacobians: int
    seconds: float
    signals: list[str]
    sigma: dict[str, float]
    points: np.ndarray
    measured: np.ndarray
    simulated: np.ndarray
    initial_simulated: np.ndarray
    start_values: dict[str, Any]
    at_bound: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    noise_levels: dict[str, float] = field(default_factory=dict)
    """Per signal, the recording's noise level (its unit), as estimated from the data before any reweighting."""

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def standard_errors(self) -> np.ndarray:
        """Infinite for a parameter the data do not determine."""
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    @property
    def intervals(self) -> np.ndarray:
        """parameters x 2: the 95 % intervals."""
        half = stats.t.ppf(0.975, max(self.dof, 1)) * self.standard_errors
        return np.column_stack([self.values - half, self.values + half])

    @property
    def correlation(self) -> np.ndarray:
        """NaN for a parameter the data do not determine."""
        se = self.standard_errors
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = self.covariance / np.outer(se, se)
        return np.where(np.isfinite(corr), corr, np.nan)

    def rms(self, simulated: np.ndarray | None = None) -> dict[str, float]:
        """RMS of simulated - measured per signal, in the signal's unit (at the estimate by default)."""
        simulated = self.simulated if simulated is None else simulated
        return {name: float(np.sqrt(np.mean((simulated[:, j] - self.measured[:, j]) ** 2)))
                for j, name in enumerate(self.signals)}

    def misfits(self) -> list[str]:
        """One text per signal the model does not fit: its RMS at the estimate beyond :data:`MISFIT_RATIO` times
        the recording's noise level."""
        rms = self.rms()
        return [f"{name}: RMS {rms[name]:.3g} at the estimate, {rms[name] / noise:.3g} times the recording's "
                f"noise level {noise:.3g}" for name, noise in self.noise_levels.items()
                if rms[name] > MISFIT_RATIO * noise]

    def poorly_excited(self) -> list[str]:
        """One text per parameter the experiment does not pin down: a correlation beyond
        :data:`CORRELATION_LIMIT` or an interval wider than the estimate."""
        found = []
        corr, intervals = self.correlation, self.intervals
        for i, name in enumerate(self.names):
            partners = [f"{other} ({corr[i, j]:+.3f})" for j, other in enumerate(self.names)
                        if j != i and abs(corr[i, j]) > CORRELATION_LIMIT]
            if partners:
                found.append(f"{name}: correlated with {', '.join(partners)}")
            width = intervals[i, 1] - intervals[i, 0]
            if not width <= abs(self.values[i]):
                found.append(f"{name}: the 95 % interval ({width:.3g} wide) is wider than the estimate")
        return found


def covariance_of(J: np.ndarray, r: np.ndarray, signals: int) -> tuple[np.ndarray, np.ndarray]:
    """The covariance of the scaled parameters, and each signal's residual variance s_j^2.

    ``J`` and ``r`` hold ``signals`` blocks of rows, one per signal. With A = J^T J and each signal's block J_j,
    the covariance is A^-1 (sum_j s_j^2 J_j^T J_j) A^-1: s^2 A^-1 when every signal has the same residual
    variance s^2, and right as well when the weights are off by a factor of each signal's own. A^-1 comes from the
    singular values of J: a parameter in a direction the data do not determine (a singular value below 1e-12 of
    the largest) gets an infinite variance and no covariances."""
    rows, p = J.shape
    per_signal = rows // signals
    dof = max(per_signal - p / signals, 1.0)
    variances = np.array([float(r[j * per_signal:(j + 1) * per_signal] @ r[j * per_signal:(j + 1) * per_signal]) / dof
                          for j in range(signals)])
    _, singular, vt = np.linalg.svd(J, full_matrices=False)
    null = singular <= singular[0] * 1e-12 if singular.size and singular[0] > 0 else np.ones(singular.size, bool)
    inverse = (vt.T * np.where(null, 0.0, 1.0 / np.where(null, 1.0, singular) ** 2)) @ vt
    middle = sum(variances[j] * J[j * per_signal:(j + 1) * per_signal].T @ J[j * per_signal:(j + 1) * per_signal]
                 for j in range(signals))
    covariance = inverse @ middle @ inverse
    undetermined = np.any(np.abs(vt[null]) > 1e-6, axis=0) if null.any() else np.zeros(p, bool)
    covariance[undetermined, :] = np.nan
    covariance[:, undetermined] = np.nan
    covariance[undetermined, undetermined] = np.inf
    return covariance, variances
