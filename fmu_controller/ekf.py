"""Discrete extended Kalman filter of the TRAS with lumped disturbance torques, eqs. (29)-(39).

Extended state x_e = [phi, dphi, psi, dpsi, z_phi, z_psi] in rad, rad/s, rad, rad/s, N.m, N.m; the
disturbances are integrators (z' = 0, eq. 29) and the encoders measure y = [phi, psi] (eq. 31, ERRATA 6).
The prediction is the explicit Euler step x + T_s f(x, u) of eq. (33) with the dynamics of
:class:`fmu_plant.tras_model.TrasModel`, and its transition matrix is Phi = I + T_s df/dx_e from the model's
analytic Jacobian (ERRATA 7). The correction uses the Joseph form (I - L C) P (I - L C)^T + L R L^T and
symmetrises P, so P stays symmetric positive definite.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fmu_plant.tras_model import TrasModel

STATE_NAMES = ("phi", "dphi", "psi", "dpsi", "z_phi", "z_psi")
"""Names of the extended state's components, in order."""


class ExtendedKalmanFilter:
    """The EKF of eqs. (35)-(39): :meth:`correct` with a measurement, then :meth:`predict` with the input.

    ``q`` (6), ``r`` (2) and ``p0`` (6) are the diagonals of Q, R and P_0, in the squared units of the
    state and measurement components; ``x0`` is the initial estimate.
    """

    __slots__ = ("model", "sample_time", "x", "P", "Q", "r_phi", "r_psi", "Phi", "_eye", "_C", "_r")

    def __init__(self, model: TrasModel, sample_time: float, q: Sequence[float], r: Sequence[float],
                 p0: Sequence[float], x0: Sequence[float]) -> None:
        self.model = model
        self.sample_time = sample_time
        self.x = [float(v) for v in x0]
        self.P = np.diag(np.asarray(p0, dtype=float))
        self.Q = np.diag(np.asarray(q, dtype=float))
        self.r_phi, self.r_psi = float(r[0]), float(r[1])
        self._eye = np.eye(6)
        self._C = np.zeros((2, 6))
        self._C[0, 0] = self._C[1, 2] = 1.0  # C_m,e of eq. (31), ERRATA 6
        self._r = np.array((self.r_phi, self.r_psi))
        self.Phi = np.eye(6)
        self.Phi[0, 1] = self.Phi[2, 3] = sample_time

    def correct(self, phi_m: float, psi_m: float) -> list[float]:
        """Innovation with the encoder angles (rad), eqs. (37)-(39); returns the corrected estimate.

        Written for few numpy calls on these 6x6 matrices: each call costs more than its arithmetic.
        """
        P = self.P
        s00, s01, s11 = P.item(0) + self.r_phi, P.item(2), P.item(14) + self.r_psi
        inv = 1.0 / (s00 * s11 - s01 * s01)
        L = P[:, 0:3:2] @ np.array(((s11 * inv, -s01 * inv), (-s01 * inv, s00 * inv)))  # P C^T S^-1
        x = self.x
        d_phi, d_psi = phi_m - x[0], psi_m - x[2]
        self.x = [xi + g0 * d_phi + g1 * d_psi for xi, (g0, g1) in zip(x, L.tolist(), strict=True)]
        A = self._eye - L @ self._C
        P = A @ P @ A.T + (L * self._r) @ L.T
        P += P.T
        P *= 0.5
        self.P = P
        return self.x

    def predict(self, F_phi: float, F_psi: float) -> None:
        """Euler step to the next sample with the applied thrusts (N), eqs. (33), (35), (36)."""
        phi, dphi, psi, dpsi, z_phi, z_psi = self.x
        model, Ts = self.model, self.sample_time
        ddphi, ddpsi = model.accelerations(phi, dphi, psi, dpsi, F_phi, F_psi, z_phi, z_psi)
        row_phi, row_psi = model.jacobian_extended(phi, dphi, psi, dpsi, F_phi, F_psi, z_phi, z_psi)
        rows = [[Ts * v for v in row_phi], [Ts * v for v in row_psi]]
        rows[0][1] += 1.0
        rows[1][3] += 1.0
        Phi = self.Phi
        Phi[1:4:2] = rows  # Phi = I + T_s df/dx_e: rows 1 and 3 carry the dynamics
        P = Phi @ self.P @ Phi.T
        P += self.Q
        P += P.T
        P *= 0.5
        self.P = P
        self.x = [phi + Ts * dphi, dphi + Ts * ddphi, psi + Ts * dpsi, dpsi + Ts * ddpsi, z_phi, z_psi]

    def snapshot(self) -> dict[str, Any]:
        """Estimate and covariance as JSON-safe lists."""
        return {"x": list(self.x), "P": self.P.tolist()}

    def restore(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`snapshot`."""
        self.x = [float(v) for v in state["x"]]
        self.P = np.array(state["P"], dtype=float)
