"""Tracking metrics of a closed-loop run, with the definitions the report prints beside them.

Definitions (after the controller's activation time t_on only):

- tracking error e = true angle - reference in use (``plant.phi - controller.phi_ref``, likewise psi);
- steady state: both references have been constant for at least ``settle`` seconds (3 s by default), so
  every move of either axis and the 3 s after it count as transient;
- largest steady-state error: max |e| over the steady-state samples;
- largest transient error: max |e| over all other samples after t_on;
- RMS error: root mean square of e over all samples after t_on;
- control effort: RMS of each PWM command after t_on, and its mean absolute change per sample (a
  chattering measure).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SETTLE_SECONDS = 3.0
METRIC_DEFINITIONS = (
    "tracking error e = true angle minus the reference in use (plant.phi - controller.phi_ref, same for psi); "
    "only samples at or after the activation time t_on count",
    f"steady state: both references have been constant for at least {SETTLE_SECONDS:g} s; every move of "
    f"either axis and the {SETTLE_SECONDS:g} s after it are transient",
    "largest steady-state error: max |e| over the steady-state samples",
    "largest transient error: max |e| over the transient samples",
    "RMS error: root mean square of e over all samples after t_on",
    "control effort: RMS of each PWM command after t_on, and its mean absolute change per sample "
    "(a chattering measure)",
)
"""The definitions, as the report prints them."""
AXES = (("phi", "azimuth"), ("psi", "pitch"))


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, as a bound on one metric."""

    metric: str
    bound: float
    text: str


PAPER_CLAIMS = (
    Claim("steady_max_phi", 0.02, "largest steady-state azimuth error below 0.02 rad"),
    Claim("steady_max_psi", 0.02, "largest steady-state pitch error below 0.02 rad"),
    Claim("transient_max_phi", 0.25, "largest transient azimuth error at most 0.25 rad"),
    Claim("transient_max_psi", 0.1, "largest transient pitch error at most 0.1 rad"),
)
"""Butt and Aschemann, Section 6."""


def steady_state_mask(time: np.ndarray, references: list[np.ndarray], t_on: float,
                      settle: float = SETTLE_SECONDS) -> np.ndarray:
    """True where t >= t_on and every reference has been constant for ``settle`` seconds."""
    last_change = np.full(time.shape, -np.inf)
    for ref in references:
        changed = np.zeros(time.shape, dtype=bool)
        changed[1:] = np.abs(np.diff(ref)) > 1e-12
        changed |= time < t_on + 1e-9  # the reference only means something from activation on
        change_times = np.where(changed, time, -np.inf)
        last_change = np.maximum(last_change, np.maximum.accumulate(change_times))
    return (time >= t_on - 1e-9) & (time - last_change >= settle - 1e-9)


def tracking_metrics(columns: list[str], data: np.ndarray, t_on: float,
                     settle: float = SETTLE_SECONDS) -> dict[str, float]:
    """The metrics defined in this module's docstring, keyed ``steady_max_phi``, ``rms_psi``, ..."""
    col = {name: data[:, i] for i, name in enumerate(columns)}
    time = col["time"]
    active = time >= t_on - 1e-9
    steady = steady_state_mask(time, [col["controller.phi_ref"], col["controller.psi_ref"]], t_on, settle)
    transient = active & ~steady
    metrics: dict[str, float] = {"t_on": t_on, "settle": settle,
                                 "steady_seconds": float(np.count_nonzero(steady)) * _step(time)}
    for axis, _ in AXES:
        error = np.abs(col[f"plant.{axis}"] - col[f"controller.{axis}_ref"])
        metrics[f"steady_max_{axis}"] = float(error[steady].max()) if steady.any() else float("nan")
        metrics[f"transient_max_{axis}"] = float(error[transient].max()) if transient.any() else 0.0
        metrics[f"rms_{axis}"] = float(np.sqrt(np.mean(error[active] ** 2)))
    for rotor in ("main", "tail"):
        u = col[f"controller.u_{rotor}"][active]
        metrics[f"effort_rms_u_{rotor}"] = float(np.sqrt(np.mean(u**2)))
        metrics[f"effort_mean_du_{rotor}"] = float(np.mean(np.abs(np.diff(u)))) if u.size > 1 else 0.0
    return metrics


def _step(time: np.ndarray) -> float:
    return float(time[1] - time[0]) if time.size > 1 else 0.0


def claim_results(metrics: dict[str, float]) -> list[tuple[Claim, float, bool]]:
    """Each paper claim with our value and whether it holds (a NaN value does not)."""
    results = []
    for claim in PAPER_CLAIMS:
        value = metrics[claim.metric]
        holds = bool(np.isfinite(value) and value <= claim.bound)
        results.append((claim, value, holds))
    return results


def meets_claims(metrics: dict[str, float]) -> bool:
    """True when every paper claim holds."""
    return all(holds for _, _, holds in claim_results(metrics))
