"""The TRAS plant without FMI: rotor lag, RK4 integration of :mod:`fmu_plant.tras_model`, and encoders.

The plant holds its PWM and disturbance inputs over each call of :meth:`PlantCore.advance` and integrates
with fixed RK4 substeps no longer than ``max_substep``. The work per call is bounded (:data:`MAX_SUBSTEPS`),
and a state that stops being finite is refused with its name and time, never returned.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import Any

from .parameters import DEFAULTS, MIN_TIME_STEP, TrasParameters
from .refusal import StepRefused
from .thrust import VENDOR_TABLES, RotorCharacteristics
from .tras_model import TrasModel

MAX_SUBSTEPS = 100_000
"""RK4 substeps one :meth:`PlantCore.advance` may take: a step of 100 s at the default 1 ms substep, longer
than the 60 s experiment; at about 4 us per substep (measured), at most about 0.4 s of work per step."""
MIN_SUBSTEP = MIN_TIME_STEP
"""s: the shortest ``max_substep``."""
MAX_NOISE_STD = math.pi
"""rad: the largest encoder noise standard deviation; noise beyond half a turn carries no angle."""
STATE_NAMES = ("phi", "dphi", "psi", "dpsi", "F_phi", "F_psi")
"""The integrated state, in the order of :meth:`PlantCore.advance`'s loop."""


@dataclass(frozen=True)
class PlantConfig:
    """Everything that configures a plant run; angles in rad, times in s, PWM normalised to [-1, 1]."""

    parameters: TrasParameters = DEFAULTS.plant
    rotors: RotorCharacteristics = VENDOR_TABLES
    thrust_scale_main: float = 1.0
    thrust_scale_tail: float = 1.0
    tau_main: float = 0.0
    tau_tail: float = 0.0
    encoder_counts: int = DEFAULTS.encoder_counts
    noise_std_phi: float = 0.0
    noise_std_psi: float = 0.0
    noise_seed: int = 0
    phi_0: float = 0.0
    dphi_0: float = 0.0
    psi_0: float = TrasModel(DEFAULTS.plant).rest_pitch()
    dpsi_0: float = 0.0
    max_substep: float = 1e-3

    def problems(self) -> list[str]:
        """Impossible settings, each as 'name = value: reason'."""
        found = self.parameters.problems()
        for name in ("thrust_scale_main", "thrust_scale_tail", "tau_main", "tau_tail",
                     "noise_std_phi", "noise_std_psi", "phi_0", "dphi_0", "psi_0", "dpsi_0"):
            value = getattr(self, name)
            if not math.isfinite(value):
                found.append(f"{name} = {value!r}: must be finite")
            elif name.startswith(("tau_", "noise_std", "thrust_scale")) and value < 0.0:
                found.append(f"{name} = {value!r}: must not be negative")
            elif name.startswith("noise_std") and value > MAX_NOISE_STD:
                found.append(f"{name} = {value!r}: must not exceed pi rad (MAX_NOISE_STD)")
        if not (math.isfinite(self.max_substep) and self.max_substep >= MIN_SUBSTEP):
            found.append(f"max_substep = {self.max_substep!r}: must be at least {MIN_SUBSTEP!r} s (MIN_SUBSTEP)")
        if self.encoder_counts < 0:
            found.append(f"encoder_counts = {self.encoder_counts!r}: must be 0 (ideal) or positive")
        return found


_WHOLE_QUANTA = 2.0**52
"""Quanta beyond which quantisation is the identity for doubles."""


def substep_count(step: float, max_substep: float) -> int:
    """The number of equal RK4 substeps no longer than ``max_substep`` (s) in ``step`` (s); a
    :class:`StepRefused` naming both beyond :data:`MAX_SUBSTEPS`."""
    ratio = step / max_substep
    if not ratio <= MAX_SUBSTEPS:
        raise StepRefused(f"communicationStepSize = {step!r} s needs {ratio:.3g} RK4 substeps of max_substep = "
                          f"{max_substep!r} s: more than MAX_SUBSTEPS = {MAX_SUBSTEPS} per step")
    return max(1, math.ceil(ratio - 1e-9))


def saturate(u: float) -> float:
    """Clip a normalised PWM command to [-1, 1]."""
    return -1.0 if u < -1.0 else 1.0 if u > 1.0 else u


class PlantCore:
    """State and time stepping of one TRAS plant.

    States: phi, dphi, psi, dpsi (rad, rad/s) and, with rotor lag, the thrusts F_phi, F_psi (N).
    Inputs, held over each step: u_main, u_tail (PWM), tau_dist_phi, tau_dist_psi (N.m).
    """

    def __init__(self, config: PlantConfig) -> None:
        self.config = config
        self.model = TrasModel(config.parameters)
        self.quantum = 2.0 * math.pi / config.encoder_counts if config.encoder_counts > 0 else 0.0
        self.rng = random.Random(config.noise_seed)
        self.u_main = 0.0
        self.u_tail = 0.0
        self.tau_dist_phi = 0.0
        self.tau_dist_psi = 0.0
        self.phi, self.dphi = config.phi_0, config.dphi_0
        self.psi, self.dpsi = config.psi_0, config.dpsi_0
        self.F_phi = self.static_thrust_tail()
        self.F_psi = self.static_thrust_main()
        self.phi_m, self.psi_m = self.measure()

    def static_thrust_main(self) -> float:
        """Steady-state main-rotor thrust for the held u_main (N)."""
        return self.config.thrust_scale_main * self.config.rotors.main.force_at(saturate(self.u_main))

    def static_thrust_tail(self) -> float:
        """Steady-state tail-rotor thrust for the held u_tail (N)."""
        return self.config.thrust_scale_tail * self.config.rotors.tail.force_at(saturate(self.u_tail))

    def reset_thrust_to_inputs(self) -> None:
        """Start the rotors in steady state for the present inputs (used at initialisation)."""
        self.F_phi = self.static_thrust_tail()
        self.F_psi = self.static_thrust_main()

    def measure(self) -> tuple[float, float]:
        """Encoder readings (rad): true angle plus optional Gaussian noise, quantised to 2 pi / counts."""
        phi, psi = self.phi, self.psi
        if self.config.noise_std_phi > 0.0:
            phi += self.rng.gauss(0.0, self.config.noise_std_phi)
        if self.config.noise_std_psi > 0.0:
            psi += self.rng.gauss(0.0, self.config.noise_std_psi)
        q = self.quantum
        if q > 0.0:  # beyond 2**52 quanta a double is already a whole number of them (and round() overflows)
            if abs(phi) < _WHOLE_QUANTA * q:
                phi = q * round(phi / q)
            if abs(psi) < _WHOLE_QUANTA * q:
                psi = q * round(psi / q)
        return phi, psi

    def advance(self, step: float, start: float = 0.0) -> None:
        """Integrate from ``start`` over ``step`` seconds with the held inputs, then sample the encoders.

        A :class:`StepRefused` names the limit if the step needs too many substeps, or the state that
        stopped being finite and when; the state is then left as it was at ``start``.
        """
        n = substep_count(step, self.config.max_substep)
        h = step / n
        Fs_phi, Fs_psi = self.static_thrust_tail(), self.static_thrust_main()
        tau_tail, tau_main = self.config.tau_tail, self.config.tau_main
        lag_phi, lag_psi = tau_tail > 0.0, tau_main > 0.0
        if not lag_phi:
            self.F_phi = Fs_phi
        if not lag_psi:
            self.F_psi = Fs_psi
        acc = self.model.accelerations
        zp, zq = self.tau_dist_phi, self.tau_dist_psi
        x0, x1, x2, x3, f0, f1 = self.phi, self.dphi, self.psi, self.dpsi, self.F_phi, self.F_psi
        i, failed = 0, False
        try:
            for i in range(n):  # noqa: B007 - i tells when a divergence happened
                # RK4 on [phi, dphi, psi, dpsi, F_phi, F_psi]; F is constant without lag.
                a1, b1 = acc(x0, x1, x2, x3, f0, f1, zp, zq)
                g1 = (Fs_phi - f0) / tau_tail if lag_phi else 0.0
                k1 = (Fs_psi - f1) / tau_main if lag_psi else 0.0
                hh = 0.5 * h
                a2, b2 = acc(x0 + hh * x1, x1 + hh * a1, x2 + hh * x3, x3 + hh * b1, f0 + hh * g1, f1 + hh * k1, zp, zq)
                g2 = (Fs_phi - (f0 + hh * g1)) / tau_tail if lag_phi else 0.0
                k2 = (Fs_psi - (f1 + hh * k1)) / tau_main if lag_psi else 0.0
                v1b, v3b = x1 + hh * a1, x3 + hh * b1
                a3, b3 = acc(x0 + hh * v1b, x1 + hh * a2, x2 + hh * v3b, x3 + hh * b2, f0 + hh * g2, f1 + hh * k2,
                             zp, zq)
                g3 = (Fs_phi - (f0 + hh * g2)) / tau_tail if lag_phi else 0.0
                k3 = (Fs_psi - (f1 + hh * k2)) / tau_main if lag_psi else 0.0
                v1c, v3c = x1 + hh * a2, x3 + hh * b2
                a4, b4 = acc(x0 + h * v1c, x1 + h * a3, x2 + h * v3c, x3 + h * b3, f0 + h * g3, f1 + h * k3, zp, zq)
                g4 = (Fs_phi - (f0 + h * g3)) / tau_tail if lag_phi else 0.0
                k4 = (Fs_psi - (f1 + h * k3)) / tau_main if lag_psi else 0.0
                v1d, v3d = x1 + h * a3, x3 + h * b3
                h6 = h / 6.0
                x0 += h6 * (x1 + 2.0 * v1b + 2.0 * v1c + v1d)
                x2 += h6 * (x3 + 2.0 * v3b + 2.0 * v3c + v3d)
                x1 += h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
                x3 += h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                f0 += h6 * (g1 + 2.0 * g2 + 2.0 * g3 + g4)
                f1 += h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        except (ValueError, OverflowError):  # math.cos(inf), or an overflow in a stage: the state diverged
            failed = True
        state = (x0, x1, x2, x3, f0, f1)
        if failed or not all(map(math.isfinite, state)):
            span = (start + i * h, start + (i + 1) * h) if failed else (start, start + step)
            raise StepRefused(self._divergence(state, *span, "RK4 substep" if failed and n > 1 else "step"))
        self.phi, self.dphi, self.psi, self.dpsi, self.F_phi, self.F_psi = x0, x1, x2, x3, f0, f1
        self.phi_m, self.psi_m = self.measure()

    @staticmethod
    def _divergence(state: tuple[float, ...], t0: float, t1: float, what: str) -> str:
        """The reason for a substep or step from ``t0`` to ``t1`` (s) that left the finite numbers."""
        named = [f"{name} = {value}" for name, value in zip(STATE_NAMES, state, strict=True)
                 if not math.isfinite(value)]
        if not named:  # a stage overflowed: name the largest state it started from
            name, value = max(zip(STATE_NAMES, state, strict=True), key=lambda item: abs(item[1]))
            named = [f"{name} = {value:.6g} overflows"]
        return f"the plant diverged in the {what} from t = {t0:.6g} s to {t1:.6g} s: {', '.join(named)}"

    # --- state snapshot (JSON-safe) -------------------------------------------------------------------
    STATE_FIELDS = ("u_main", "u_tail", "tau_dist_phi", "tau_dist_psi", "phi", "dphi", "psi", "dpsi",
                    "F_phi", "F_psi", "phi_m", "psi_m")

    def snapshot(self) -> dict[str, Any]:
        """Everything that determines the future, the noise generator included, as JSON-safe values."""
        version, internal, gauss_next = self.rng.getstate()
        state = {name: getattr(self, name) for name in self.STATE_FIELDS}
        state["rng"] = [version, list(internal), gauss_next]
        return state

    def restore(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`snapshot`."""
        for name in self.STATE_FIELDS:
            setattr(self, name, float(state[name]))
        version, internal, gauss_next = state["rng"]
        self.rng.setstate((version, tuple(internal), gauss_next))
