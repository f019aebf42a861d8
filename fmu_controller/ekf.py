"""Discrete extended Kalman filter of the TRAS with lumped disturbance torques, eqs. (29)-(39).

Extended state x_e = [phi, dphi, psi, dpsi, z_phi, z_psi] in rad, rad/s, rad, rad/s, N.m, N.m; the
disturbances are integrators (z' = 0, eq. 29) and the encoders measure y = [phi, psi] (eq. 31, ERRATA 6).
The prediction is the explicit Euler step x + T_s f(x, u) of eq. (33) with the dynamics of
:class:`fmu_plant.model.tras_model.TrasModel`, and its transition matrix is Phi = I + T_s df/dx_e from the model's
analytic Jacobian (ERRATA 7). The correction uses the Joseph form (I - L C) P (I - L C)^T + L R L^T.

Plain Python on floats, written out for the structure (no numpy: each numpy call on a 6x6 matrix costs
more than its arithmetic, see ``docs/controller-design.md``):

- P is symmetric: only its 21 entries on and above the diagonal are stored and computed, so it is
  symmetric by construction;
- C picks phi and psi, so the gain L = P C^T S^-1 needs columns 0 and 2 of P and a 2x2 inverse, and
  I - L C is the identity except in columns 0 and 2;
- Phi is the identity plus T_s in (0, 1) and (2, 3) and two dense rows 1 and 3 (the accelerations), so
  Phi P Phi^T needs two dense rows of Phi P and a few dot products.

``tests/helpers/ekf_reference.py`` keeps the dense numpy form of the same equations; a test checks that both agree
to round-off.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

from fmu_plant.model.tras_model import TrasModel

STATE_NAMES = ("phi", "dphi", "psi", "dpsi", "z_phi", "z_psi")
"""Names of the extended state's components, in order."""

SIZE = len(STATE_NAMES)
UPPER = tuple((i, k) for i in range(SIZE) for k in range(i, SIZE))
"""(row, column) of the 21 stored covariance entries, row by row on and above the diagonal."""
Upper = tuple[float, float, float, float, float, float, float, float, float, float, float, float, float, float, float,
              float, float, float, float, float, float]
"""The 21 stored covariance entries (:data:`UPPER` order), a tuple of fixed length: compiled code keeps it unboxed."""
State = tuple[float, float, float, float, float, float]
"""An extended state x_e (:data:`STATE_NAMES` order), a tuple of fixed length like :data:`Upper`."""


def upper_triangle(matrix: Sequence[Sequence[float]]) -> Upper:
    """The 21 entries of a symmetric 6x6 matrix on and above its diagonal, in :data:`UPPER` order."""
    return cast(Upper, tuple(float(matrix[i][k]) for i, k in UPPER))


def full_matrix(upper: Sequence[float]) -> list[list[float]]:
    """The symmetric 6x6 matrix (rows of floats) from its 21 entries in :data:`UPPER` order."""
    matrix = [[0.0] * SIZE for _ in range(SIZE)]
    for (i, k), value in zip(UPPER, upper, strict=True):
        matrix[i][k] = matrix[k][i] = value
    return matrix


class ExtendedKalmanFilter:
    """The EKF of eqs. (35)-(39): :meth:`correct` with a measurement, then :meth:`predict` with the input.

    ``q`` (6), ``r`` (2) and ``p0`` (6) are the diagonals of Q, R and P_0, in the squared units of the
    state and measurement components; ``x0`` is the initial estimate. ``x`` is the estimate (:data:`State`)
    and ``p`` the covariance's 21 upper entries (:data:`UPPER` order); :meth:`covariance` gives P whole.
    """

    __slots__ = ("model", "sample_time", "x", "p", "q", "r_phi", "r_psi")

    def __init__(self, model: TrasModel, sample_time: float, q: Sequence[float], r: Sequence[float],
                 p0: Sequence[float], x0: Sequence[float]) -> None:
        self.model = model
        self.sample_time = float(sample_time)
        self.x: State = cast(State, tuple(float(v) for v in x0))
        self.p: Upper = cast(Upper, tuple(float(p0[i]) if i == k else 0.0 for i, k in UPPER))
        self.q = cast(State, tuple(float(v) for v in q))  # the diagonal of Q, one entry per state
        self.r_phi, self.r_psi = float(r[0]), float(r[1])

    def covariance(self) -> list[list[float]]:
        """The error covariance P (6x6, rows), in the squared units of x_e."""
        return full_matrix(self.p)

    def correct(self, phi_m: float, psi_m: float) -> State:
        """Innovation with the encoder angles (rad), eqs. (37)-(39); returns the corrected estimate."""
        (p00, p01, p02, p03, p04, p05, p11, p12, p13, p14, p15, p22, p23, p24, p25,
         p33, p34, p35, p44, p45, p55) = self.p
        r0, r1 = self.r_phi, self.r_psi
        # S = C P C^T + R and its inverse [[a00, a01], [a01, a11]].
        s00, s11 = p00 + r0, p22 + r1
        inv = 1.0 / (s00 * s11 - p02 * p02)
        a00, a01, a11 = s11 * inv, -p02 * inv, s00 * inv
        # L = P C^T S^-1: row i from (P_i0, P_i2).
        l00, l01 = p00 * a00 + p02 * a01, p00 * a01 + p02 * a11
        l10, l11 = p01 * a00 + p12 * a01, p01 * a01 + p12 * a11
        l20, l21 = p02 * a00 + p22 * a01, p02 * a01 + p22 * a11
        l30, l31 = p03 * a00 + p23 * a01, p03 * a01 + p23 * a11
        l40, l41 = p04 * a00 + p24 * a01, p04 * a01 + p24 * a11
        l50, l51 = p05 * a00 + p25 * a01, p05 * a01 + p25 * a11
        x0, x1, x2, x3, x4, x5 = self.x
        d0, d1 = phi_m - x0, psi_m - x2
        self.x = x = (x0 + l00 * d0 + l01 * d1, x1 + l10 * d0 + l11 * d1, x2 + l20 * d0 + l21 * d1,
                      x3 + l30 * d0 + l31 * d1, x4 + l40 * d0 + l41 * d1, x5 + l50 * d0 + l51 * d1)
        # B = (I - L C) P: B_ij = P_ij - L_i0 P_0j - L_i1 P_2j, the entries that the next line needs.
        b00, b01, b02 = p00 - l00 * p00 - l01 * p02, p01 - l00 * p01 - l01 * p12, p02 - l00 * p02 - l01 * p22
        b03, b04, b05 = p03 - l00 * p03 - l01 * p23, p04 - l00 * p04 - l01 * p24, p05 - l00 * p05 - l01 * p25
        b10, b11, b12 = p01 - l10 * p00 - l11 * p02, p11 - l10 * p01 - l11 * p12, p12 - l10 * p02 - l11 * p22
        b13, b14, b15 = p13 - l10 * p03 - l11 * p23, p14 - l10 * p04 - l11 * p24, p15 - l10 * p05 - l11 * p25
        b20, b22 = p02 - l20 * p00 - l21 * p02, p22 - l20 * p02 - l21 * p22
        b23, b24, b25 = p23 - l20 * p03 - l21 * p23, p24 - l20 * p04 - l21 * p24, p25 - l20 * p05 - l21 * p25
        b30, b32 = p03 - l30 * p00 - l31 * p02, p23 - l30 * p02 - l31 * p22
        b33, b34, b35 = p33 - l30 * p03 - l31 * p23, p34 - l30 * p04 - l31 * p24, p35 - l30 * p05 - l31 * p25
        b40, b42 = p04 - l40 * p00 - l41 * p02, p24 - l40 * p02 - l41 * p22
        b44, b45 = p44 - l40 * p04 - l41 * p24, p45 - l40 * p05 - l41 * p25
        b50, b52, b55 = p05 - l50 * p00 - l51 * p02, p25 - l50 * p02 - l51 * p22, p55 - l50 * p05 - l51 * p25
        # P = B (I - L C)^T + L R L^T: P_ik = B_ik - L_k0 (B_i0 - r0 L_i0) - L_k1 (B_i2 - r1 L_i1), i <= k.
        e00, e01 = b00 - r0 * l00, b02 - r1 * l01
        e10, e11 = b10 - r0 * l10, b12 - r1 * l11
        e20, e21 = b20 - r0 * l20, b22 - r1 * l21
        e30, e31 = b30 - r0 * l30, b32 - r1 * l31
        e40, e41 = b40 - r0 * l40, b42 - r1 * l41
        e50, e51 = b50 - r0 * l50, b52 - r1 * l51
        self.p = (
            b00 - l00 * e00 - l01 * e01, b01 - l10 * e00 - l11 * e01, b02 - l20 * e00 - l21 * e01,
            b03 - l30 * e00 - l31 * e01, b04 - l40 * e00 - l41 * e01, b05 - l50 * e00 - l51 * e01,
            b11 - l10 * e10 - l11 * e11, b12 - l20 * e10 - l21 * e11, b13 - l30 * e10 - l31 * e11,
            b14 - l40 * e10 - l41 * e11, b15 - l50 * e10 - l51 * e11,
            b22 - l20 * e20 - l21 * e21, b23 - l30 * e20 - l31 * e21, b24 - l40 * e20 - l41 * e21,
            b25 - l50 * e20 - l51 * e21,
            b33 - l30 * e30 - l31 * e31, b34 - l40 * e30 - l41 * e31, b35 - l50 * e30 - l51 * e31,
            b44 - l40 * e40 - l41 * e41, b45 - l50 * e40 - l51 * e41,
            b55 - l50 * e50 - l51 * e51,
        )
        return x

    def predict(self, F_phi: float, F_psi: float) -> None:
        """Euler step to the next sample with the applied thrusts (N), eqs. (33), (35), (36)."""
        phi, dphi, psi, dpsi, z_phi, z_psi = self.x
        model, T = self.model, self.sample_time
        ddphi, ddpsi = model.accelerations(phi, dphi, psi, dpsi, F_phi, F_psi, z_phi, z_psi)
        row_phi, row_psi = model.jacobian_extended(phi, dphi, psi, dpsi, F_phi, F_psi, z_phi, z_psi)
        # Rows 1 (f) and 3 (g) of Phi = I + T_s df/dx_e; row 0 is e_0 + T e_1, row 2 is e_2 + T e_3.
        f0, f1, f2, f3, f4, f5 = row_phi
        f0, f1, f2, f3, f4, f5 = T * f0, T * f1 + 1.0, T * f2, T * f3, T * f4, T * f5
        g0, g1, g2, g3, g4, g5 = row_psi
        g0, g1, g2, g3, g4, g5 = T * g0, T * g1, T * g2, T * g3 + 1.0, T * g4, T * g5
        (p00, p01, p02, p03, p04, p05, p11, p12, p13, p14, p15, p22, p23, p24, p25,
         p33, p34, p35, p44, p45, p55) = self.p
        # M = Phi P: rows 0 and 2 where needed, rows 1 and 3 whole; rows 4 and 5 are those of P.
        m00, m01, m02 = p00 + T * p01, p01 + T * p11, p02 + T * p12
        m03, m04, m05 = p03 + T * p13, p04 + T * p14, p05 + T * p15
        m22, m23, m24, m25 = p22 + T * p23, p23 + T * p33, p24 + T * p34, p25 + T * p35
        m10 = f0 * p00 + f1 * p01 + f2 * p02 + f3 * p03 + f4 * p04 + f5 * p05
        m11 = f0 * p01 + f1 * p11 + f2 * p12 + f3 * p13 + f4 * p14 + f5 * p15
        m12 = f0 * p02 + f1 * p12 + f2 * p22 + f3 * p23 + f4 * p24 + f5 * p25
        m13 = f0 * p03 + f1 * p13 + f2 * p23 + f3 * p33 + f4 * p34 + f5 * p35
        m14 = f0 * p04 + f1 * p14 + f2 * p24 + f3 * p34 + f4 * p44 + f5 * p45
        m15 = f0 * p05 + f1 * p15 + f2 * p25 + f3 * p35 + f4 * p45 + f5 * p55
        m30 = g0 * p00 + g1 * p01 + g2 * p02 + g3 * p03 + g4 * p04 + g5 * p05
        m31 = g0 * p01 + g1 * p11 + g2 * p12 + g3 * p13 + g4 * p14 + g5 * p15
        m32 = g0 * p02 + g1 * p12 + g2 * p22 + g3 * p23 + g4 * p24 + g5 * p25
        m33 = g0 * p03 + g1 * p13 + g2 * p23 + g3 * p33 + g4 * p34 + g5 * p35
        m34 = g0 * p04 + g1 * p14 + g2 * p24 + g3 * p34 + g4 * p44 + g5 * p45
        m35 = g0 * p05 + g1 * p15 + g2 * p25 + g3 * p35 + g4 * p45 + g5 * p55
        # P = M Phi^T + Q, each entry i <= k from whichever of rows i, k of Phi is sparse.
        q0, q1, q2, q3, q4, q5 = self.q
        self.p = (
            m00 + T * m01 + q0, m10 + T * m11, m02 + T * m03, m30 + T * m31, m04, m05,
            f0 * m10 + f1 * m11 + f2 * m12 + f3 * m13 + f4 * m14 + f5 * m15 + q1,
            m12 + T * m13, g0 * m10 + g1 * m11 + g2 * m12 + g3 * m13 + g4 * m14 + g5 * m15, m14, m15,
            m22 + T * m23 + q2, m32 + T * m33, m24, m25,
            g0 * m30 + g1 * m31 + g2 * m32 + g3 * m33 + g4 * m34 + g5 * m35 + q3, m34, m35,
            p44 + q4, p45, p55 + q5,
        )
        self.x = (phi + T * dphi, dphi + T * ddphi, psi + T * dpsi, dpsi + T * ddpsi, z_phi, z_psi)

    def snapshot(self) -> dict[str, Any]:
        """Estimate and covariance (6x6 rows) as JSON-safe lists."""
        return {"x": list(self.x), "P": self.covariance()}

    def restore(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`snapshot`."""
        self.x = cast(State, tuple(float(v) for v in state["x"]))
        self.p = upper_triangle(state["P"])
