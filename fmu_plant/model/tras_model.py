"""Equations of motion of the TRAS: eqs. (8)-(14) of Butt and Aschemann, with the corrections of ``docs/errata.md``.

This module is the single source of truth for the dynamics. The plant FMU integrates it, the controller's
EKF and equivalent control use it, and the tests compare against it.

Frames and signs: phi is the azimuth and psi the pitch (rad), psi > 0 raises the main rotor. F_phi is the
tail rotor's thrust (N), acting on the azimuth through the lever l_t cos(psi); F_psi is the main rotor's
thrust (N), acting on the pitch through l_m. z_phi and z_psi are extra torques (N.m) on each axis.

With A = m_m l_m^2 + m_t l_t^2, C = 2 m_cw l_cw^2, J = A - C, a = m_m l_m - m_t l_t, b = 2 m_cw l_cw:

    J_phi(psi) ddphi = F_phi l_t cos(psi) + J dphi dpsi sin(2 psi) - k_phi phi - c_phi dphi + z_phi
    J_psi      ddpsi = F_psi l_m - J dphi^2 sin(2 psi) / 2 - c_psi dpsi - k_psi psi
                       - g (a cos(psi) + b sin(psi)) + z_psi
    J_phi(psi) = A cos^2(psi) + C sin^2(psi) + J_z,    J_psi = A + C + J_x
"""

from __future__ import annotations

import math

from .parameters import TrasParameters

Row = tuple[float, float, float, float, float, float]
"""One row of the extended model's Jacobian (:meth:`TrasModel.jacobian_extended`): six floats, whose fixed length
lets the compiled cores pass it unboxed."""


class TrasModel:
    """The lumped constants of one parameter set and the functions of eqs. (8)-(14).

    Pure Python on floats: every call is a handful of multiplications, far cheaper than numpy on 2-vectors.
    """

    __slots__ = (
        "parameters", "A", "C", "J", "J_psi", "J_z", "a", "b", "l_m", "l_t",
        "c_phi", "c_psi", "k_phi", "k_psi", "g_a", "g_b",
    )

    def __init__(self, parameters: TrasParameters) -> None:
        p = parameters
        self.parameters = p
        self.A = p.m_m * p.l_m**2 + p.m_t * p.l_t**2
        self.C = 2.0 * p.m_cw * p.l_cw**2
        self.J = self.A - self.C
        self.J_psi = self.A + self.C + p.J_x
        self.J_z = p.J_z
        self.a = p.m_m * p.l_m - p.m_t * p.l_t
        self.b = 2.0 * p.m_cw * p.l_cw
        self.l_m, self.l_t = p.l_m, p.l_t
        self.c_phi, self.c_psi = p.c_phi, p.c_psi
        self.k_phi, self.k_psi = p.k_phi, p.k_psi
        self.g_a, self.g_b = p.g * self.a, p.g * self.b

    def J_phi(self, psi: float) -> float:
        """Azimuth inertia at pitch ``psi`` (kg.m2), eq. (10)."""
        c, s = math.cos(psi), math.sin(psi)
        return self.A * c * c + self.C * s * s + self.J_z

    def gravity_torque(self, psi: float) -> float:
        """Restoring torque of the masses about the pitch axis, g (a cos psi + b sin psi) (N.m)."""
        return self.g_a * math.cos(psi) + self.g_b * math.sin(psi)

    def accelerations(
        self, phi: float, dphi: float, psi: float, dpsi: float,
        F_phi: float, F_psi: float, z_phi: float = 0.0, z_psi: float = 0.0,
    ) -> tuple[float, float]:
        """Angular accelerations (ddphi, ddpsi) in rad/s2 for thrusts F (N) and extra torques z (N.m)."""
        c, s = math.cos(psi), math.sin(psi)
        sin2 = 2.0 * s * c
        J_phi = self.A * c * c + self.C * s * s + self.J_z
        ddphi = (F_phi * self.l_t * c + self.J * dphi * dpsi * sin2
                 - self.k_phi * phi - self.c_phi * dphi + z_phi) / J_phi
        ddpsi = (F_psi * self.l_m - 0.5 * self.J * dphi * dphi * sin2 - self.c_psi * dpsi
                 - self.k_psi * psi - (self.g_a * c + self.g_b * s) + z_psi) / self.J_psi
        return ddphi, ddpsi

    def jacobian_extended(
        self, phi: float, dphi: float, psi: float, dpsi: float,
        F_phi: float, F_psi: float, z_phi: float, z_psi: float,
    ) -> tuple[Row, Row]:
        """Rows d(ddphi)/dx_e and d(ddpsi)/dx_e of the extended model, x_e = [phi, dphi, psi, dpsi, z_phi, z_psi].

        The other rows of df/dx_e are constant: d(phi)'/d(dphi) = d(psi)'/d(dpsi) = 1, and z' = 0 (eq. 29).
        """
        c, s = math.cos(psi), math.sin(psi)
        sin2, cos2 = 2.0 * s * c, c * c - s * s
        J_phi = self.A * c * c + self.C * s * s + self.J_z
        dJ_phi = -self.J * sin2  # d J_phi / d psi
        num_phi = (F_phi * self.l_t * c + self.J * dphi * dpsi * sin2
                   - self.k_phi * phi - self.c_phi * dphi + z_phi)
        dnum_phi_dpsi = -F_phi * self.l_t * s + 2.0 * self.J * dphi * dpsi * cos2
        row_phi = (
            -self.k_phi / J_phi,
            (self.J * dpsi * sin2 - self.c_phi) / J_phi,
            (dnum_phi_dpsi * J_phi - num_phi * dJ_phi) / (J_phi * J_phi),
            self.J * dphi * sin2 / J_phi,
            1.0 / J_phi,
            0.0,
        )
        row_psi = (
            0.0,
            -self.J * dphi * sin2 / self.J_psi,
            (-self.J * dphi * dphi * cos2 - self.k_psi + self.g_a * s - self.g_b * c) / self.J_psi,
            -self.c_psi / self.J_psi,
            0.0,
            1.0 / self.J_psi,
        )
        return row_phi, row_psi

    def energy(self, phi: float, dphi: float, psi: float, dpsi: float) -> float:
        """Total mechanical energy T + U (J), eqs. (3)-(4) with the factor 2 of ERRATA 1."""
        c, s = math.cos(psi), math.sin(psi)
        kinetic = 0.5 * ((self.A * c * c + self.C * s * s + self.J_z) * dphi * dphi + self.J_psi * dpsi * dpsi)
        potential = (0.5 * self.k_phi * phi * phi + 0.5 * self.k_psi * psi * psi
                     + self.g_a * s + self.g_b * (1.0 - c))
        return kinetic + potential

    def rest_pitch(self) -> float:
        """Pitch angle at rest without thrust, atan2(-a, b) (rad), for k_psi = 0 (ERRATA 9)."""
        return math.atan2(-self.a, self.b)

    def holding_force(self, psi: float) -> float:
        """Main-rotor thrust (N) that holds the beam still at pitch ``psi``."""
        return (self.gravity_torque(psi) + self.k_psi * psi) / self.l_m
