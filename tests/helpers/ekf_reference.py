"""The EKF of :mod:`fmu_controller.ekf` in dense numpy form: the reference its structured form is checked against.

The same equations with whole 6x6 matrices: L = P C^T (C P C^T + R)^-1, x += L (y - C x), the Joseph form
P = (I - L C) P (I - L C)^T + L R L^T, then x += T_s f(x, u) and P = Phi P Phi^T + Q with
Phi = I + T_s df/dx_e; P is symmetrised after each update.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fmu_plant.model.tras_model import TrasModel


class DenseExtendedKalmanFilter:
    """Same interface as :class:`fmu_controller.ekf.ExtendedKalmanFilter`; ``P`` is a 6x6 numpy array."""

    def __init__(self, model: TrasModel, sample_time: float, q: Sequence[float], r: Sequence[float],
                 p0: Sequence[float], x0: Sequence[float]) -> None:
        self.model = model
        self.sample_time = sample_time
        self.x = np.array(x0, dtype=float)
        self.P = np.diag(np.asarray(p0, dtype=float))
        self.Q = np.diag(np.asarray(q, dtype=float))
        self.R = np.diag(np.asarray(r, dtype=float))
        self.C = np.zeros((2, 6))
        self.C[0, 0] = self.C[1, 2] = 1.0

    def correct(self, phi_m: float, psi_m: float) -> list[float]:
        P, C = self.P, self.C
        L = P @ C.T @ np.linalg.inv(C @ P @ C.T + self.R)
        self.x = self.x + L @ (np.array((phi_m, psi_m)) - C @ self.x)
        A = np.eye(6) - L @ C
        P = A @ P @ A.T + L @ self.R @ L.T
        self.P = 0.5 * (P + P.T)
        return self.x.tolist()

    def predict(self, F_phi: float, F_psi: float) -> None:
        phi, dphi, psi, dpsi, z_phi, z_psi = self.x.tolist()
        model, Ts = self.model, self.sample_time
        ddphi, ddpsi = model.accelerations(phi, dphi, psi, dpsi, F_phi, F_psi, z_phi, z_psi)
        rows = model.jacobian_extended(phi, dphi, psi, dpsi, F_phi, F_psi, z_phi, z_psi)
        Phi = np.eye(6)
        Phi[0, 1] = Phi[2, 3] = Ts
        Phi[1] += Ts * np.array(rows[0])
        Phi[3] += Ts * np.array(rows[1])
        P = Phi @ self.P @ Phi.T + self.Q
        self.P = 0.5 * (P + P.T)
        self.x = self.x + Ts * np.array((dphi, ddphi, dpsi, ddpsi, 0.0, 0.0))
