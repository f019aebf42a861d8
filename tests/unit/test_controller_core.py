"""The controller's pieces without FMI: model Jacobian, references, thrust map, control law, EKF, core."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from ekf_reference import DenseExtendedKalmanFilter

from fmu_controller.controller import ControllerConfig, ControllerCore
from fmu_controller.ekf import ExtendedKalmanFilter, upper_triangle
from fmu_controller.ismc import IntegralSlidingMode
from fmu_controller.reference import AxisReference, Move, ReferenceGenerator
from fmu_controller.thrust_map import ControllerThrustMaps, InverseThrustMap, resample
from fmu_plant.model.parameters import DEFAULTS
from fmu_plant.model.thrust import VENDOR_TABLES
from fmu_plant.model.tras_model import TrasModel
from fmu_plant.plant import PlantConfig, PlantCore

MODEL = TrasModel(DEFAULTS.plant)
TS = DEFAULTS.sample_time
EXACT_MAPS = ControllerThrustMaps(VENDOR_TABLES, 81)
"""81 points on the vendor table's own PWM grid: the controller's map is then the plant's table."""


# --- model Jacobian -------------------------------------------------------------------------------------
@pytest.mark.parametrize("state", [
    (0.3, -0.7, 0.4, 1.1, 0.35, 0.42, 0.01, -0.02),
    (-1.2, 2.0, -0.45, -0.6, -0.2, 0.1, -0.03, 0.05),
    (0.0, 0.0, 1.3, 0.0, 0.9, 0.0, 0.0, 0.0),
])
def test_jacobian_extended_matches_central_differences(state: tuple[float, ...]) -> None:
    rows = MODEL.jacobian_extended(*state)
    x_indices = (0, 1, 2, 3, 6, 7)  # x_e = [phi, dphi, psi, dpsi, z_phi, z_psi] within the call's arguments
    for j, index in enumerate(x_indices):
        h = 1e-6
        up, down = list(state), list(state)
        up[index] += h
        down[index] -= h
        numeric = [(a - b) / (2 * h) for a, b in zip(MODEL.accelerations(*up), MODEL.accelerations(*down),
                                                    strict=True)]
        for row, value in zip(rows, numeric, strict=True):
            assert row[j] == pytest.approx(value, rel=1e-7, abs=1e-7)


# --- references -------------------------------------------------------------------------------------------
def test_quintic_move_is_rest_to_rest_and_c2() -> None:
    axis = AxisReference((Move(1.0, 0.8, 2.0), Move(0.0, 0.0, 0.0), Move(4.0, -0.3, 1.5)))
    axis.start(0.1)
    assert axis.evaluate(0.5) == (0.1, 0.0, 0.0)
    assert axis.evaluate(3.5) == (0.8, 0.0, 0.0)
    assert axis.evaluate(10.0) == (-0.3, 0.0, 0.0)
    dt = 1e-4
    t = np.arange(0.0, 6.0, dt)
    x = np.array([axis.evaluate(ti) for ti in t])
    # derivatives by finite differences agree with the analytic rate and acceleration: C2 everywhere
    assert np.max(np.abs(np.gradient(x[:, 0], dt) - x[:, 1])) < 1e-6
    assert np.max(np.abs(np.gradient(x[:, 1], dt) - x[:, 2])) < 1e-3  # jerk jumps at the ends: O(dt)
    assert np.max(np.abs(np.diff(x[:, 2]))) < 1e-2  # continuous acceleration
    first, second = t < 3.5, t > 3.5  # quintic peaks: acceleration 10 / sqrt(3) d / T^2, rate 1.875 d / T
    assert x[first, 2].max() == pytest.approx(10 / math.sqrt(3) * 0.7 / 2.0**2, rel=1e-6)
    assert x[second, 1].min() == pytest.approx(-1.875 * 1.1 / 1.5, rel=1e-6)


@pytest.mark.parametrize(("axis", "index", "field", "value", "reason"), [
    ("psi", 1, "target", 1.2, "outside the reference range"),
    ("phi", 2, "target", -1.6, "outside the reference range"),
    ("psi", 2, "start", 8.0, "before the end of psi_move1"),
    ("phi", 1, "start", 4.0, "before t_on"),
    ("phi", 1, "duration", -1.0, "must not be negative"),
    ("psi", 3, "target", math.nan, "must be finite"),
])
def test_bad_reference_moves_are_named(axis: str, index: int, field: str, value: float, reason: str) -> None:
    config = ControllerConfig()
    moves = list(getattr(config, f"{axis}_moves"))
    moves[index - 1] = dataclasses.replace(moves[index - 1], **{field: value})
    problems = dataclasses.replace(config, **{f"{axis}_moves": tuple(moves)}).problems()
    assert len(problems) == 1
    assert problems[0].startswith(f"{axis}_move{index}_{field} = {value!r}: ") and reason in problems[0]


def test_default_configuration_is_valid_and_is_the_paper_scenario() -> None:
    config = ControllerConfig()
    assert config.problems() == []
    assert config.t_on == 5.0 and config.T_s == 1e-3
    used = [m for m in config.phi_moves + config.psi_moves if m.used]
    assert max(m.end for m in used) + 3.0 <= 60.0  # a settled window before the end of the 60 s run
    pitch_up = ReferenceGenerator(config.phi_moves, config.psi_moves)
    pitch_up.start(0.0, MODEL.rest_pitch())
    for move in config.phi_moves:  # the azimuth moves while the pitch is up: the coupling acts
        assert min(pitch_up.evaluate(t)[3] for t in np.linspace(move.start, move.end, 50)) >= 0.2


# --- inverse thrust map -----------------------------------------------------------------------------------
def test_inverse_map_is_exact_on_its_range_and_flags_saturation() -> None:
    coarse = InverseThrustMap(resample(VENDOR_TABLES.main, 21))
    for force in np.linspace(coarse.force_min + 1e-9, coarse.force_max - 1e-9, 97):
        u, applied, saturated = coarse.command(float(force))
        assert applied == force and not saturated
        assert coarse.table.force_at(u) == pytest.approx(force, abs=1e-12)
    assert coarse.command(5.0) == (1.0, coarse.force_max, True)
    assert coarse.command(-5.0) == (-1.0, coarse.force_min, True)
    # 81 points reproduce the vendor table; 21 points differ from it between the nodes, as an identified map
    assert EXACT_MAPS.tail.table.force == pytest.approx(VENDOR_TABLES.tail.force, abs=1e-15)
    assert max(abs(coarse.table.force_at(u) - VENDOR_TABLES.main.force_at(u))
               for u in np.linspace(-1, 1, 401)) > 1e-3


# --- control law -------------------------------------------------------------------------------------------
def _law(**changes: float) -> IntegralSlidingMode:
    gains = dict(sample_time=TS, alpha_phi1=5.0, alpha_phi0=6.0, alpha_psi1=4.0, alpha_psi0=13.0, eta_phi=0.0,
                 eta_psi=0.0, epsilon_phi=0.1, epsilon_psi=0.1, cos_psi_min=0.25) | changes
    return IntegralSlidingMode(MODEL, **gains)


def _close_loop_on_true_state(law: IntegralSlidingMode, reference: ReferenceGenerator, seconds: float,
                              plant: PlantCore) -> np.ndarray:
    """The control law on the plant's true state (ideal sensor), thrusts through the exact map."""
    law.reset()
    rows = []
    step = law.sample_time
    for k in range(round(seconds / step)):
        t = k * step
        ref = reference.evaluate(t)
        F_phi, F_psi = law.forces((plant.phi, plant.dphi, plant.psi, plant.dpsi, 0.0, 0.0), ref)
        plant.u_tail, _, saturated_phi = EXACT_MAPS.tail.command(F_phi)
        plant.u_main, _, saturated_psi = EXACT_MAPS.main.command(F_psi)
        assert not (saturated_phi or saturated_psi)
        law.integrate(saturated_phi, saturated_psi)
        rows.append((t, law.s_phi, law.s_psi, law.e_phi, law.e_psi))
        plant.advance(step)
    return np.array(rows)


def _offset_reference(plant: PlantCore, d_phi: float, d_psi: float) -> ReferenceGenerator:
    reference = ReferenceGenerator((Move(0.5, 0.6, 2.0),), (Move(0.8, 0.35, 2.0),))
    reference.start(plant.phi - d_phi, plant.psi - d_psi)
    return reference


def test_equivalent_control_keeps_s_constant_and_the_error_follows_eq_22() -> None:
    e0_phi, e0_psi = 0.05, -0.03
    drift = {}
    for sample_time in (TS, TS / 2):
        plant = PlantCore(PlantConfig(encoder_counts=0, psi_0=0.1))
        law = _law(sample_time=sample_time)
        rows = _close_loop_on_true_state(law, _offset_reference(plant, e0_phi, e0_psi), 3.0, plant)
        t, s_phi, s_psi, e_phi, e_psi = rows.T
        # s starts at alpha_1 e(0) (at rest, integral zero) and stays there
        assert s_phi[0] == pytest.approx(5.0 * e0_phi, rel=1e-12)
        assert s_psi[0] == pytest.approx(4.0 * e0_psi, rel=1e-12)
        drift[sample_time] = (np.max(np.abs(s_phi / s_phi[0] - 1)), np.max(np.abs(s_psi / s_psi[0] - 1)))
        # azimuth: e'' + 5 e' + 6 e = 0, roots -2 and -3, e(0) = e0, e'(0) = 0
        analytic_phi = e0_phi * (3.0 * np.exp(-2.0 * t) - 2.0 * np.exp(-3.0 * t))
        # pitch: e'' + 4 e' + 13 e = 0, roots -2 +- 3i
        analytic_psi = e0_psi * np.exp(-2.0 * t) * (np.cos(3.0 * t) + 2.0 / 3.0 * np.sin(3.0 * t))
        assert np.max(np.abs(e_phi - analytic_phi)) < 5e-3 * e0_phi
        assert np.max(np.abs(e_psi - analytic_psi)) < 5e-3 * abs(e0_psi)
        assert np.max(e_psi) > 0.1 * abs(e0_psi)  # the pitch error overshoots, as the complex roots say
    # the small drift of s is the zero-order hold of the sampled law: it halves with the sample time
    assert max(drift[TS]) < 5e-3
    for full, half in zip(drift[TS], drift[TS / 2], strict=True):
        assert half / full == pytest.approx(0.5, abs=0.02)


def test_reaching_phase_decreases_v_as_eq_27_requires() -> None:
    plant = PlantCore(PlantConfig(encoder_counts=0, psi_0=0.1))
    eta, epsilon = 2.0, 1e-3
    law = _law(eta_phi=eta, eta_psi=eta, epsilon_phi=epsilon, epsilon_psi=epsilon)
    rows = _close_loop_on_true_state(law, _offset_reference(plant, 0.05, -0.03), 0.5, plant)
    t, s_phi, s_psi = rows[:, 0], rows[:, 1], rows[:, 2]
    V = 0.5 * (s_phi**2 + s_psi**2)
    outside = V > (10 * epsilon) ** 2
    assert np.all(np.diff(V)[outside[1:]] < 0.0)
    # outside the boundary layer each |s| falls at the switching height eta: the reaching time is |s0| / eta
    for s in (s_phi, s_psi):
        reach = t[np.argmax(np.abs(s) < 10 * epsilon)]
        assert reach == pytest.approx((abs(s[0]) - 10 * epsilon) / eta, abs=5e-3)
        assert np.max(np.abs(s[t > reach + 0.05])) < 10 * epsilon
    assert V[-1] < 1e-4 * V[0]


def test_integrals_hold_while_the_pwm_is_saturated() -> None:
    law = _law(eta_phi=1.0, eta_psi=1.0)
    law.reset()
    x = (0.2, 0.0, 0.1, 0.0, 0.0, 0.0)
    ref = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    law.forces(x, ref)
    law.integrate(True, False)
    assert law.integral_phi == 0.0 and law.integral_psi == pytest.approx(TS * 0.1, rel=1e-15)
    law.forces(x, ref)
    law.integrate(False, True)
    assert law.integral_phi == pytest.approx(TS * 0.2, rel=1e-15)
    assert law.integral_psi == pytest.approx(TS * 0.1, rel=1e-15)


def test_core_anti_windup_holds_the_integral_of_the_saturated_axis() -> None:
    core = ControllerCore(ControllerConfig(t_on=0.0), 0.0, 0.0)
    core.sample(0.0, 0.0, 0.0)  # activated at phi = 0 ...
    saturated = []
    for k in range(1, 400):  # ... then the azimuth reads 0.5 rad off: the tail rotor saturates for a while
        before = core.law.integral_phi
        core.sample(k * TS, 0.5, 0.0)
        saturated.append(abs(core.u_tail) == 1.0)
        assert (core.law.integral_phi == before) == saturated[-1]
        assert abs(core.u_main) < 1.0
    assert 50 < sum(saturated) < 399


def test_near_pi_over_2_the_output_stays_bounded_and_one_warning_is_given() -> None:
    law = _law(eta_phi=1.0, eta_psi=1.0)
    law.reset()
    bound = None
    for psi in np.linspace(1.3, math.pi / 2, 200).tolist() + [math.pi / 2, -math.pi / 2]:
        F_phi, F_psi = law.forces((0.1, 0.0, psi, 0.0, 0.0, 0.0), (0.0,) * 6)
        assert math.isfinite(F_phi) and math.isfinite(F_psi)
        bound = abs(F_phi) if bound is None else max(bound, abs(F_phi))
    # |F_phi| <= J_phi (alpha_phi0 |e| + eta + k_phi |phi| / J_phi) / (l_t cos_psi_min), J_phi <= J_phi(1.3)
    J_phi_max, J_phi_min = MODEL.J_phi(1.3), MODEL.J_phi(math.pi / 2)
    assert bound <= J_phi_max * (6.0 * 0.1 + 1.0 + MODEL.k_phi * 0.1 / J_phi_min) / (MODEL.l_t * 0.25)
    assert len(law.warnings) == 1 and "cos_psi_min = 0.25" in law.warnings[0]


# --- EKF --------------------------------------------------------------------------------------------------
def _ekf_on_plant_data(encoder_counts: int, seconds: float) -> np.ndarray:
    """The EKF with the default Q, R, P_0 on open-loop plant data with torques injected on both axes.

    The plant starts moving (phi' = 0.8, psi' = -0.5 rad/s); the EKF starts at the measured angles at rest.
    Rows: t, dphi error, dpsi error (rad/s), z_phi_hat, z_psi_hat (N.m), dphi, dpsi (rad/s).
    """
    start = dict(phi_0=0.2, dphi_0=0.8, psi_0=0.0, dpsi_0=-0.5)
    plant = PlantCore(PlantConfig(encoder_counts=encoder_counts, **start))
    plant.tau_dist_phi, plant.tau_dist_psi = TORQUES
    config = ControllerConfig()
    x0 = (plant.phi_m, 0.0, plant.psi_m, 0.0, 0.0, 0.0)
    ekf = ExtendedKalmanFilter(MODEL, TS, config.q, config.r, config.p0, x0)
    rows = []
    for k in range(round(seconds / TS)):
        t = k * TS
        x = ekf.correct(plant.phi_m, plant.psi_m)
        rows.append((t, x[1] - plant.dphi, x[3] - plant.dpsi, x[4], x[5], plant.dphi, plant.dpsi))
        plant.u_main = 0.33 + 0.1 * math.sin(2.1 * t)
        plant.u_tail = 0.25 * math.sin(1.3 * t + 0.4)
        ekf.predict(VENDOR_TABLES.tail.force_at(plant.u_tail), VENDOR_TABLES.main.force_at(plant.u_main))
        plant.advance(TS)
        if k % 97 == 0:
            P = np.array(ekf.covariance())
            assert np.array_equal(P, P.T) and np.all(np.linalg.eigvalsh(P) > 0.0)
    return np.array(rows)


TORQUES = (0.015, -0.012)
"""Constant disturbance torques injected on the azimuth and the pitch (N.m)."""


def test_ekf_converges_to_the_rates_and_the_injected_torques() -> None:
    rows = _ekf_on_plant_data(encoder_counts=0, seconds=8.0)
    t = rows[:, 0]
    late = rows[t >= 2.0]
    assert np.std(late[:, 5]) > 0.1 and np.std(late[:, 6]) > 0.05  # the axes really move
    assert np.max(np.abs(rows[0, 1:3])) > 0.4  # the EKF starts with the rates wrong
    assert np.max(np.abs(late[:, 1])) < 5e-3 and np.max(np.abs(late[:, 2])) < 5e-3  # rad/s
    for column, torque in zip((3, 4), TORQUES, strict=True):
        assert np.max(np.abs(late[:, column] / torque - 1.0)) < 0.05


@pytest.mark.slow
def test_ekf_with_4096_count_encoders_estimates_the_torques_within_5_percent() -> None:
    rows = _ekf_on_plant_data(encoder_counts=4096, seconds=12.0)
    late = rows[rows[:, 0] >= 2.0]
    assert np.sqrt(np.mean(late[:, 1] ** 2)) < 3e-3 and np.sqrt(np.mean(late[:, 2] ** 2)) < 3e-3  # rad/s
    window = round(0.5 / TS)  # quantisation noise averages out over half a second
    for column, torque in zip((3, 4), TORQUES, strict=True):
        smoothed = np.convolve(late[:, column], np.ones(window) / window, mode="valid")
        assert np.max(np.abs(smoothed / torque - 1.0)) < 0.05
        assert np.mean(late[:, column]) == pytest.approx(torque, rel=0.01)


def test_ekf_prediction_is_the_explicit_euler_step_of_the_model() -> None:
    x0 = (0.1, 0.2, 0.3, -0.1, 0.01, 0.02)
    ekf = ExtendedKalmanFilter(MODEL, TS, [0.0] * 6, [1e-6, 1e-6], [1e-6] * 6, x0)
    ekf.predict(0.3, 0.4)
    a_phi, a_psi = MODEL.accelerations(0.1, 0.2, 0.3, -0.1, 0.3, 0.4, 0.01, 0.02)
    assert ekf.x == (0.1 + TS * 0.2, 0.2 + TS * a_phi, 0.3 - TS * 0.1, -0.1 + TS * a_psi, 0.01, 0.02)
    rows = MODEL.jacobian_extended(0.1, 0.2, 0.3, -0.1, 0.3, 0.4, 0.01, 0.02)
    Phi = np.eye(6)
    Phi[0, 1] = Phi[2, 3] = TS
    Phi[1] += TS * np.array(rows[0])
    Phi[3] += TS * np.array(rows[1])
    assert np.allclose(ekf.covariance(), Phi @ np.diag([1e-6] * 6) @ Phi.T, rtol=1e-14, atol=0)


class _TwinFilters:
    """The structured EKF driving a controller, with the dense numpy form fed the same inputs beside it;
    every update compares the two."""

    def __init__(self, structured: ExtendedKalmanFilter, config: ControllerConfig) -> None:
        self.structured = structured
        self.dense = DenseExtendedKalmanFilter(structured.model, structured.sample_time, config.q, config.r,
                                               config.p0, structured.x)
        self.worst = 0.0

    @property
    def x(self) -> list[float]:
        return self.structured.x

    def _compare(self) -> None:
        P, dense = np.array(self.structured.covariance()), self.dense.P
        assert np.array_equal(P, P.T) and np.all(np.linalg.eigvalsh(P) > 0.0)
        scale = np.sqrt(np.outer(np.diag(dense), np.diag(dense)))  # |P_ik| <= sqrt(P_ii P_kk)
        self.worst = max(self.worst, float(np.max(np.abs(P - dense) / scale)),
                         float(np.max(np.abs(np.array(self.structured.x) - self.dense.x))))

    def correct(self, phi_m: float, psi_m: float) -> tuple[float, ...]:
        self.dense.correct(phi_m, psi_m)
        x = self.structured.correct(phi_m, psi_m)
        self._compare()
        return x

    def predict(self, F_phi: float, F_psi: float) -> None:
        self.dense.predict(F_phi, F_psi)
        self.structured.predict(F_phi, F_psi)
        self._compare()


@pytest.mark.slow
def test_structured_ekf_equals_the_dense_numpy_form_on_random_inputs() -> None:
    rng = np.random.default_rng(13)
    for trial in range(20):
        names = ("q_z_phi", "r_phi", "r_psi", "p0_dphi")
        config = ControllerConfig(**dict(zip(names, 10.0 ** rng.uniform(-9, -3, len(names)), strict=True)))
        x0 = rng.normal(0.0, [1.0, 2.0, 0.5, 2.0, 0.02, 0.02])
        twin = _TwinFilters(ExtendedKalmanFilter(MODEL, TS, config.q, config.r, config.p0, x0), config)
        # A dense random covariance, so that every entry of the structured form is exercised.
        G = rng.normal(size=(6, 6)) * np.sqrt(config.p0)
        twin.structured.p = upper_triangle(G @ G.T + np.diag(config.p0))
        twin.dense.P = np.array(twin.structured.covariance())
        for _ in range(50):
            twin.correct(*rng.normal([x0[0], x0[2]], 0.05))
            twin.predict(*rng.uniform((-0.1, -0.05), (0.1, 0.4)))
        assert twin.worst < 1e-11, trial  # round-off, amplified by the random P's condition


@pytest.mark.slow
def test_structured_ekf_equals_the_dense_numpy_form_in_the_closed_loop() -> None:
    config = ControllerConfig(t_on=0.5, phi_moves=(Move(1.5, 0.6, 1.5),), psi_moves=(Move(1.0, 0.1, 1.5),))
    plant = PlantCore(PlantConfig(tau_main=0.05, noise_std_phi=1e-3, noise_std_psi=1e-3))
    plant.tau_dist_phi, plant.tau_dist_psi = TORQUES
    core = ControllerCore(config, plant.phi_m, plant.psi_m)
    core.ekf = twin = _TwinFilters(core.ekf, config)
    for k in range(4000):
        core.sample(k * TS, plant.phi_m, plant.psi_m)
        plant.u_main, plant.u_tail = core.u_main, core.u_tail
        plant.advance(TS)
    assert plant.psi > 0.05 and plant.phi > 0.5  # the loop really moved the beam
    assert twin.worst < 1e-12


# --- core -------------------------------------------------------------------------------------------------
def test_before_t_on_the_pwm_is_zero_and_the_reference_starts_from_the_measured_pose() -> None:
    config = ControllerConfig(t_on=0.05)
    core = ControllerCore(config, 0.01, -0.45)
    assert (core.phi_hat, core.psi_hat, core.phi_ref, core.psi_ref) == (0.01, -0.45, 0.01, -0.45)
    for k in range(50):
        core.sample(k * TS, 0.01, -0.45)
        assert (core.u_main, core.u_tail, core.s_phi, core.s_psi, core.F_phi_cmd) == (0.0,) * 5
    assert not core.active and core.phi_hat == pytest.approx(0.01, abs=1e-4)
    core.sample(0.05 - 1e-15, 0.012, -0.44)  # t_on up to rounding
    assert core.active and (core.phi_ref, core.psi_ref) == (0.012, -0.44)
    assert core.u_main != 0.0 and core.law.integral_psi != 0.0


def test_snapshot_round_trip_through_json_continues_bit_identically() -> None:
    config = ControllerConfig(t_on=0.2)
    measurements = [(0.1 * math.sin(0.7 * k * TS), -0.45 + 0.2 * math.sin(0.3 * k * TS)) for k in range(2000)]

    def run(core: ControllerCore, first: int, last: int) -> list[tuple[float, ...]]:
        out = []
        for k in range(first, last):
            core.sample(k * TS, *measurements[k])
            out.append(tuple(getattr(core, name) for name in ControllerCore.OUTPUTS))
        return out

    core = ControllerCore(config, *measurements[0])
    run(core, 0, 1000)
    saved = json.dumps(core.snapshot())
    first = run(core, 1000, 2000)
    fresh = ControllerCore(config, 0.0, 0.0)
    fresh.restore(json.loads(saved))
    assert run(fresh, 1000, 2000) == first


def test_sample_instants_stay_on_the_grid_under_a_summed_host_clock() -> None:
    """ECOS adds its steps up (t += 1 ms); the samples still fall on start + k T_s, as fmpy's k * h does."""
    from fmu_controller.controller import sample_times

    summed = 0.0
    for k in range(60000):
        assert sample_times(0.0, summed, 1e-3, 1e-3) == [k * 1e-3]
        summed += 1e-3
    assert summed != 60.0  # the host clock really drifted
    assert sample_times(0.5, 0.5 + 3e-3, 4e-3, 1e-3) == [0.5 + k * 1e-3 for k in range(3, 7)]
    assert sample_times(0.0, 0.0, 1.5e-3, 1e-3) == [0.0, 1e-3]  # any step: the grid samples in [t, t + h)
    assert sample_times(0.0, 1.5e-3, 0.5e-3, 1e-3) == []  # none inside: the outputs are held
    assert sample_times(0.0, 1.5e-3, 1.5e-3, 1e-3) == [2e-3]
