"""Multi-variable integral sliding mode control, eqs. (17)-(28) with ERRATA 4 and 5.

Per axis i in (phi, psi), with e = x - x_d (eq. 17) and the integral I = int_{t_on}^t e dt:

    s_i  = e' + alpha_i1 e + alpha_i0 I                             (19)
    nu_i = x_d'' - alpha_i1 e' - alpha_i0 e                         (25)
    v_i  = nu_i - eta_i tanh(s_i / epsilon_i)                       (ERRATA 5, boundary layer)
           - kappa_i (s_i - b_i tanh(s_i / b_i))                     (reaching term, kappa_i = 0 in the paper)

The thrusts make the model's acceleration equal v_i. The model is affine in the thrusts,
ddphi = a_phi + l_t cos(psi) F_phi / J_phi(psi) and ddpsi = a_psi + l_m F_psi / J_psi, where a_phi, a_psi
are the accelerations of :meth:`fmu_plant.model.tras_model.TrasModel.accelerations` at zero thrust with the
estimated disturbances, so

    F_phi = J_phi(psi) (v_phi - a_phi) / (l_t cos psi),   F_psi = J_psi (v_psi - a_psi) / l_m,

which is eqs. (23)-(24) as corrected by ERRATA 4 plus the switching part of ERRATA 5.

The reaching term is this project's addition for the rig's rotors, off by default (``reach_gain`` kappa = 0
leaves the paper's law exactly): it adds almost nothing while |s| stays within its band b (its slope at s = 0
is zero), so encoder quantisation and noise see only the paper's gains, and it adds the gain kappa (1/s) on
the part of s beyond the band, so a torque step or a kick that drives s out of it is braked hard. Near psi = +-pi/2
(ERRATA 8) cos psi is bounded away from zero by ``cos_psi_min``, so the azimuth thrust stays finite; the
first time that bound acts, a warning is queued. The integrals start at activation (:meth:`reset`) and
hold while that axis's PWM is saturated (anti-windup).
"""

from __future__ import annotations

import math
from typing import ClassVar

from fmu_plant.model.tras_model import TrasModel

from .ekf import State
from .reference import Reference


def reaching(s: float, gain: float, band: float) -> float:
    """The reaching term gain (s - band tanh(s / band)) in rad/s2 for the sliding variable ``s`` (rad/s): about
    gain s^3 / (3 band^2) inside the band, gain (|s| - band) sgn(s) far beyond it."""
    return gain * (s - band * math.tanh(s / band))


class IntegralSlidingMode:
    """The control law: estimated extended state and reference in, thrusts F_phi, F_psi (N) out.

    After :meth:`forces`, ``s_phi``, ``s_psi`` (rad/s) hold the sliding variables and ``e_phi``,
    ``e_psi`` (rad) the tracking errors; ``integral_phi``, ``integral_psi`` (rad.s) are the integral
    states; ``warnings`` collects messages for the log.
    """

    __slots__ = ("model", "sample_time", "alpha_phi1", "alpha_phi0", "alpha_psi1", "alpha_psi0",
                 "eta_phi", "eta_psi", "epsilon_phi", "epsilon_psi", "cos_psi_min", "reach_gain_phi",
                 "reach_band_phi", "reach_gain_psi", "reach_band_psi",
                 "integral_phi", "integral_psi", "s_phi", "s_psi", "e_phi", "e_psi", "guard_warned",
                 "warnings")

    def __init__(self, model: TrasModel, sample_time: float, *, alpha_phi1: float, alpha_phi0: float,
                 alpha_psi1: float, alpha_psi0: float, eta_phi: float, eta_psi: float,
                 epsilon_phi: float, epsilon_psi: float, cos_psi_min: float, warnings: list[str] | None = None,
                 reach_gain_phi: float = 0.0, reach_band_phi: float = 1.0, reach_gain_psi: float = 0.0,
                 reach_band_psi: float = 1.0) -> None:
        """The law for ``model`` sampled every ``sample_time`` (s); the gains are keyword arguments: alpha_*1
        (1/s) and alpha_*0 (1/s2) of the error dynamics, eta_* (rad/s2) and epsilon_* (rad/s) of the switching
        part, reach_gain_* (1/s) and reach_band_* (rad/s) of the reaching term, and cos_psi_min (1), the bound of
        the pi/2 guard; ``warnings`` collects the log messages."""
        self.model = model
        self.sample_time = sample_time
        self.alpha_phi1, self.alpha_phi0 = alpha_phi1, alpha_phi0
        self.alpha_psi1, self.alpha_psi0 = alpha_psi1, alpha_psi0
        self.eta_phi, self.eta_psi = eta_phi, eta_psi
        self.epsilon_phi, self.epsilon_psi = epsilon_phi, epsilon_psi
        self.cos_psi_min = cos_psi_min
        self.reach_gain_phi, self.reach_band_phi = reach_gain_phi, reach_band_phi
        self.reach_gain_psi, self.reach_band_psi = reach_gain_psi, reach_band_psi
        self.guard_warned = False
        self.warnings: list[str] = [] if warnings is None else warnings
        self.reset()

    def reset(self) -> None:
        """Zero the integrals and sliding variables (at activation)."""
        self.integral_phi = self.integral_psi = 0.0
        self.s_phi = self.s_psi = self.e_phi = self.e_psi = 0.0

    def forces(self, x: State, ref: Reference) -> tuple[float, float]:
        """Thrusts (F_phi, F_psi) in N for the estimate x = [phi, dphi, psi, dpsi, z_phi, z_psi] and the
        reference ref = [phi_d, dphi_d, ddphi_d, psi_d, dpsi_d, ddpsi_d] (rad, rad/s, rad/s2)."""
        phi, dphi, psi, dpsi, z_phi, z_psi = x
        phi_d, dphi_d, ddphi_d, psi_d, dpsi_d, ddpsi_d = ref
        e_phi, de_phi = phi - phi_d, dphi - dphi_d
        e_psi, de_psi = psi - psi_d, dpsi - dpsi_d
        self.e_phi, self.e_psi = e_phi, e_psi
        self.s_phi = s_phi = de_phi + self.alpha_phi1 * e_phi + self.alpha_phi0 * self.integral_phi
        self.s_psi = s_psi = de_psi + self.alpha_psi1 * e_psi + self.alpha_psi0 * self.integral_psi
        v_phi = (ddphi_d - self.alpha_phi1 * de_phi - self.alpha_phi0 * e_phi
                 - self.eta_phi * math.tanh(s_phi / self.epsilon_phi))
        v_psi = (ddpsi_d - self.alpha_psi1 * de_psi - self.alpha_psi0 * e_psi
                 - self.eta_psi * math.tanh(s_psi / self.epsilon_psi))
        if self.reach_gain_phi > 0.0:
            v_phi -= reaching(s_phi, self.reach_gain_phi, self.reach_band_phi)
        if self.reach_gain_psi > 0.0:
            v_psi -= reaching(s_psi, self.reach_gain_psi, self.reach_band_psi)
        model = self.model
        a_phi, a_psi = model.accelerations(phi, dphi, psi, dpsi, 0.0, 0.0, z_phi, z_psi)
        cos_psi = math.cos(psi)
        if abs(cos_psi) < self.cos_psi_min:
            cos_psi = math.copysign(self.cos_psi_min, cos_psi)
            if not self.guard_warned:
                self.guard_warned = True
                self.warnings.append(
                    f"pitch estimate psi_hat = {psi:.4g} rad is near +-pi/2, where the tail rotor loses its "
                    f"azimuth authority l_t cos(psi): cos(psi) is bounded by cos_psi_min = {self.cos_psi_min}"
                    " in the control law (reported once)")
        F_phi = model.J_phi(psi) * (v_phi - a_phi) / (model.l_t * cos_psi)
        F_psi = model.J_psi * (v_psi - a_psi) / model.l_m
        return F_phi, F_psi

    def integrate(self, saturated_phi: bool, saturated_psi: bool) -> None:
        """Advance the integrals by one sample with the last errors, except on a saturated axis."""
        if not saturated_phi:
            self.integral_phi += self.sample_time * self.e_phi
        if not saturated_psi:
            self.integral_psi += self.sample_time * self.e_psi

    STATE_FIELDS: ClassVar[tuple[str, ...]] = ("integral_phi", "integral_psi", "s_phi", "s_psi", "e_phi", "e_psi")

    def snapshot(self) -> dict[str, float | bool]:
        """Integrals, last sliding variables and errors, and whether the pi/2 warning was given."""
        state: dict[str, float | bool] = {name: getattr(self, name) for name in self.STATE_FIELDS}
        state["guard_warned"] = self.guard_warned
        return state

    def restore(self, state: dict[str, float | bool]) -> None:
        """Inverse of :meth:`snapshot`."""
        for name in self.STATE_FIELDS:
            setattr(self, name, float(state[name]))
        self.guard_warned = bool(state["guard_warned"])
