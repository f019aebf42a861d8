"""Actuation metrics of a closed-loop run: whether the PWM behind a tracking result is one the rig can take.

Definitions, per rotor (main, tail), over the samples from ``t_on + ACTUATION_DELAY`` to the end (the pull-in
at activation is left out, as it is in any rig test):

- at a limit: the share of samples with |u| at the PWM limit (|u| >= 1 - 1e-9, the controller saturates to
  exactly +-1);
- RMS above 5 Hz: the RMS of the PWM after a 4th-order Butterworth high-pass at 5 Hz, run forwards and
  backwards (zero phase, ``scipy.signal.sosfiltfilt``): the part of the PWM a DC motor and its power stage
  only turn into heat and noise;
- total variation: sum |u[k+1] - u[k]| per second (1/s);
- speed reversals: changes of the rotor's turning direction per minute, counted on the recorded rotor speed
  (``plant.omega_*``, rpm) with a hysteresis of +-``REVERSAL_BAND`` rpm, so tachometer noise about zero
  speed counts no reversal.

A metric whose window has too few samples (or whose sample rate cannot resolve 5 Hz) is NaN and its claim
does not apply.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from .metrics import Claim, claim_results, tracking_metrics

ACTUATION_DELAY = 1.0
"""s after t_on at which the actuation window starts."""
HIGH_PASS_HZ = 5.0
HIGH_PASS_ORDER = 4
PWM_LIMIT = 1.0
LIMIT_TOLERANCE = 1e-9
REVERSAL_BAND = 100.0
"""rpm: a reversal is a crossing from above +REVERSAL_BAND to below -REVERSAL_BAND rpm, or back."""
ROTORS = ("main", "tail")

ACTUATION_CLAIMS = tuple(
    claim for rotor in ROTORS for claim in (
        Claim(f"at_limit_{rotor}", 0.01, f"{rotor} rotor PWM at a limit at most 1 % of the time", "actuation"),
        Claim(f"hf_rms_{rotor}", 0.05, f"{rotor} rotor PWM RMS above 5 Hz at most 0.05", "actuation"),
    ))
"""What a rig can take: the targets a tracking result's actuation must meet (this project's, not the paper's)."""
ACTUATION_DEFINITIONS = (
    f"actuation window: from t_on + {ACTUATION_DELAY:g} s to the end",
    "at a limit: share of the window's samples with |PWM| at its limit 1",
    f"RMS above {HIGH_PASS_HZ:g} Hz: RMS of the PWM after a {HIGH_PASS_ORDER}th-order Butterworth high-pass at "
    f"{HIGH_PASS_HZ:g} Hz, applied forwards and backwards (zero phase)",
    "total variation: sum of |PWM change| per second",
    f"speed reversals: changes of the rotor's turning direction per minute, with a hysteresis of "
    f"±{REVERSAL_BAND:g} rpm on the recorded rotor speed",
)
"""The definitions, as the reports print them."""


def actuation_metrics(columns: list[str], data: np.ndarray, t_on: float) -> dict[str, float]:
    """The metrics of this module's docstring, keyed ``at_limit_main``, ``hf_rms_tail``, ``tv_main`` (1/s),
    ``reversals_tail`` (1/min), and the window's sample count ``samples_actuation``."""
    col = {name: data[:, i] for i, name in enumerate(columns)}
    time = col["time"]
    if time.size:  # a run that starts after t_on: the controller activates at its first sample
        t_on = max(t_on, float(time[0]))
    window = time >= t_on + ACTUATION_DELAY - 1e-9
    t = time[window]
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    metrics: dict[str, float] = {"samples_actuation": int(t.size)}
    for rotor in ROTORS:
        u = col[f"controller.u_{rotor}"][window]
        metrics[f"at_limit_{rotor}"] = limit_share(u) if u.size else math.nan
        metrics[f"hf_rms_{rotor}"] = high_frequency_rms(u, duration)
        metrics[f"tv_{rotor}"] = float(np.sum(np.abs(np.diff(u)))) / duration if duration > 0.0 else math.nan
        speed_name = f"plant.omega_{rotor}"
        speed = col[speed_name][window] if speed_name in col else np.empty(0)
        metrics[f"reversals_{rotor}"] = (60.0 * reversal_count(speed) / duration
                                         if duration > 0.0 and speed.size else math.nan)
    return metrics


def limit_share(u: np.ndarray) -> float:
    """The share of samples of the PWM ``u`` at its limit (0 to 1)."""
    return float(np.count_nonzero(np.abs(u) >= PWM_LIMIT - LIMIT_TOLERANCE)) / u.size


def high_frequency_rms(u: np.ndarray, duration: float) -> float:
    """RMS of ``u`` (uniformly sampled over ``duration`` s) above :data:`HIGH_PASS_HZ`, zero phase; NaN when
    the samples are too few for the filter or too sparse to resolve the corner frequency."""
    if u.size < 2 or duration <= 0.0:
        return math.nan
    rate = (u.size - 1) / duration
    if rate <= 2.0 * HIGH_PASS_HZ:
        return math.nan
    sos = signal.butter(HIGH_PASS_ORDER, HIGH_PASS_HZ, btype="highpass", fs=rate, output="sos")
    padding = 3 * (2 * len(sos) + 1)  # sosfiltfilt's default padding needs more samples than this
    if u.size <= padding:
        return math.nan
    high = signal.sosfiltfilt(sos, u)
    return float(np.sqrt(np.mean(high**2)))


def reversal_count(speed: np.ndarray, band: float = REVERSAL_BAND) -> int:
    """Changes of sign of ``speed`` (rpm) that go from beyond +band to beyond -band or back."""
    side = np.zeros(speed.shape, dtype=np.int8)
    side[speed > band] = 1
    side[speed < -band] = -1
    sides = side[side != 0]
    return int(np.count_nonzero(sides[1:] != sides[:-1]))


def actuation_results(metrics: dict[str, float]) -> list[tuple[Claim, float, bool | None]]:
    """Each actuation target with its value and whether it holds (``None``: NaN, the target does not apply)."""
    return [(claim, metrics[claim.metric], None if math.isnan(metrics[claim.metric])
             else bool(metrics[claim.metric] <= claim.bound)) for claim in ACTUATION_CLAIMS]


def meets_actuation(metrics: dict[str, float]) -> bool:
    """True when at least one actuation target applies and every one that applies holds."""
    applying = [holds for _, _, holds in actuation_results(metrics) if holds is not None]
    return bool(applying) and all(applying)


def closed_loop_metrics(columns: list[str], data: np.ndarray, t_on: float) -> dict[str, float]:
    """The tracking metrics of :mod:`cosim.metrics` and the actuation metrics of this module, in one dict."""
    return tracking_metrics(columns, data, t_on) | actuation_metrics(columns, data, t_on)


def _verdict(results: list[tuple[Claim, float, bool | None]]) -> str:
    applying = [holds for _, _, holds in results if holds is not None]
    return "not applicable" if not applying else "met" if all(applying) else "not met"


def actuation_verdict(metrics: dict[str, float]) -> str:
    """'met', 'not met' or 'not applicable' for the actuation targets."""
    return _verdict(actuation_results(metrics))


def overall_verdict(metrics: dict[str, float]) -> str:
    """The two verdicts of a run in one phrase, e.g. 'tracking met, actuation not met': a tracking result
    counts only with an actuation the rig can take."""
    return f"tracking {_verdict(claim_results(metrics))}, actuation {actuation_verdict(metrics)}"
