"""The PWM profile of the identification experiment, and the ranges it keeps to on a rig.

The profile (:func:`design`) is piecewise constant, on the sample grid:

1. rest: both PWMs 0 for :data:`REST` seconds, so the recording starts from the beam at rest (the fit takes
   the initial angles from these samples);
2. main-rotor steps around hover: u_main steps to :data:`HOVER` (0.30, which holds psi near 0), then every
   3-5 s to a new level between hover - 0.10 and hover + 0.10, alternately below and above it, so the pitch
   swings both ways through the damping c_psi and the rotor's speed dynamics;
3. tail-rotor pulses: every 4-7 s a pulse of 0.6-1.5 s, of alternating sign and 0.12-0.25 in size, so the
   azimuth rings against the cable (k_phi) and decays (c_phi);
4. rest again for the last :data:`REST` seconds: the beam settles back, with both rotors off.

Levels and times are drawn from ``numpy.random.default_rng(seed)``. The ranges (:data:`SAFE`) are checked on the
plant's simulated response before anything is written (:func:`check_safe`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REST = 3.0
"""s of rest at the start and at the end."""
HOVER = 0.30
"""u_main that holds the nominal beam near psi = 0 (F_psi = 0.248 N)."""
MAIN_STEP = (0.04, 0.10)
"""Size of a main-rotor step away from hover (1)."""
MAIN_HOLD = (3.0, 5.0)
"""s between main-rotor steps."""
TAIL_PULSE = (0.12, 0.25)
"""Size of a tail-rotor pulse (1)."""
TAIL_WIDTH = (0.6, 1.5)
"""s, how long a tail-rotor pulse lasts."""
TAIL_GAP = (4.0, 7.0)
"""s between the starts of two tail-rotor pulses."""
MIN_DURATION = 2 * REST + 10.0
"""s: a shorter experiment has too little motion to identify anything."""


@dataclass(frozen=True)
class Range:
    """A closed interval [low, high] of one signal, in its unit."""

    low: float
    high: float
    unit: str

    def __str__(self) -> str:
        return f"[{self.low:g}, {self.high:g}] {self.unit}"


SAFE = {
    "u_main": Range(0.0, 0.45, "(PWM)"),
    "u_tail": Range(-0.30, 0.30, "(PWM)"),
    "phi": Range(-1.2, 1.2, "rad"),
    "psi": Range(-0.6, 0.5, "rad"),
}
"""The ranges the experiment keeps to. PWM: the main rotor only forward and below 0.45 (about 1.5 times the hover
thrust), the tail rotor within +-0.30. Angles: the azimuth within +-1.2 rad, inside the +-1.5 rad the project's
references use, so the cable is never wound far; the pitch from the rest angle (-0.49 rad on the nominal plant,
the rig's lower stop) up to 0.5 rad, below the 0.6 rad the references reach."""


def _uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    return float(rng.uniform(*bounds))


def design(duration: float, period: float, seed: int, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The sample times (s, from 0) and the PWMs (samples x 2: u_main, u_tail) of a ``duration``-second
    experiment at ``period`` seconds; ``scale`` (at most 1) shrinks the steps and pulses."""
    samples = int(round(duration / period)) + 1
    time = np.arange(samples) * period
    u = np.zeros((samples, 2))
    rng = np.random.default_rng(seed)
    end = duration - REST
    u_main = u[:, 0]
    u_main[(time >= REST) & (time < end)] = HOVER
    t, sign = REST + _uniform(rng, MAIN_HOLD), -1.0 if rng.random() < 0.5 else 1.0
    while t < end - MAIN_HOLD[0]:
        level = HOVER + sign * scale * _uniform(rng, MAIN_STEP)
        hold = _uniform(rng, MAIN_HOLD)
        u_main[(time >= t) & (time < min(t + hold, end))] = level
        t, sign = t + hold, -sign
    u_tail = u[:, 1]
    t, sign = REST + 1.5, 1.0 if rng.random() < 0.5 else -1.0
    while t < end - TAIL_WIDTH[1] - 2.0:
        width = _uniform(rng, TAIL_WIDTH)
        u_tail[(time >= t) & (time < t + width)] = sign * scale * _uniform(rng, TAIL_PULSE)
        t, sign = t + _uniform(rng, TAIL_GAP), -sign
    return time, np.round(u, 6)


def excursions(signals: dict[str, np.ndarray], time: np.ndarray) -> list[str]:
    """Where ``signals`` (by the names of :data:`SAFE`) leave their safe range: one text per signal."""
    found = []
    for name, values in signals.items():
        allowed = SAFE[name]
        outside = np.flatnonzero((values < allowed.low) | (values > allowed.high))
        if outside.size:
            k = outside[np.argmax(np.abs(values[outside]))]
            found.append(f"{name} reaches {values[k]:.3g} {allowed.unit} at t = {time[k]:.3g} s, outside the safe "
                         f"range {allowed}")
    return found
