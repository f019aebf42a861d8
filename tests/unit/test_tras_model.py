"""The TRAS equations and the plant core against analytic results and conservation laws."""

from __future__ import annotations

import math

import pytest

from fmu_plant.model.parameters import DEFAULTS
from fmu_plant.model.thrust import VENDOR_TABLES
from fmu_plant.model.tras_model import TrasModel
from fmu_plant.plant import PlantConfig, PlantCore

MODEL = TrasModel(DEFAULTS.plant)


def run(core: PlantCore, seconds: float, step: float = 1e-3) -> None:
    for _ in range(round(seconds / step)):
        core.advance(step)


def test_rest_pitch_is_the_papers_value() -> None:
    p = DEFAULTS.plant
    a, b = p.m_m * p.l_m - p.m_t * p.l_t, 2 * p.m_cw * p.l_cw
    assert MODEL.rest_pitch() == pytest.approx(math.atan2(-a, b), abs=1e-15)
    assert MODEL.rest_pitch() == pytest.approx(-0.491, abs=5e-4)
    assert MODEL.gravity_torque(MODEL.rest_pitch()) == pytest.approx(0.0, abs=1e-15)


def test_holding_force_at_zero_pitch_matches_the_parameter_file() -> None:
    force = MODEL.holding_force(0.0)
    assert force == pytest.approx(0.2478, abs=1e-4)  # parameters.toml: "F_psi = 0.2478 N"
    assert VENDOR_TABLES.main.pwm_for(force) == pytest.approx(0.30, abs=0.01)


def test_holding_force_keeps_the_beam_level() -> None:
    config = PlantConfig(psi_0=0.0, encoder_counts=0)
    core = PlantCore(config)
    core.u_main = VENDOR_TABLES.main.pwm_for(MODEL.holding_force(0.0))
    core.u_tail = VENDOR_TABLES.tail.pwm_for(0.0)
    run(core, 10.0)
    assert abs(core.psi) < 1e-9 and abs(core.phi) < 1e-9


def test_without_thrust_the_beam_stays_exactly_at_rest() -> None:
    core = PlantCore(PlantConfig(thrust_scale_main=0.0, thrust_scale_tail=0.0, encoder_counts=0))
    run(core, 20.0)
    assert core.psi == pytest.approx(MODEL.rest_pitch(), abs=1e-12)
    assert abs(core.phi) < 1e-12 and abs(core.dphi) < 1e-12 and abs(core.dpsi) < 1e-12


@pytest.mark.slow
def test_with_u_zero_the_beam_stays_at_the_rest_angle_within_the_tables_zero_offset() -> None:
    """The vendor table gives a few 1e-5 N at u = 0; the beam settles where that offset predicts."""
    core = PlantCore(PlantConfig(encoder_counts=0))
    F0_main, F0_tail = VENDOR_TABLES.main.force_at(0.0), VENDOR_TABLES.tail.force_at(0.0)
    # Equilibrium: g (a cos psi + b sin psi) = F0_main l_m, k_phi phi = F0_tail l_t cos psi.
    r = math.hypot(MODEL.g_a, MODEL.g_b)
    psi_eq = math.asin(F0_main * MODEL.l_m / r) - math.atan2(MODEL.g_a, MODEL.g_b)
    phi_eq = F0_tail * MODEL.l_t * math.cos(psi_eq) / MODEL.k_phi
    worst = 0.0
    for _ in range(60):
        run(core, 1.0)
        worst = max(worst, abs(core.psi - MODEL.rest_pitch()))
    assert worst < 2.5 * abs(psi_eq - MODEL.rest_pitch()) + 1e-12
    assert worst < 1e-4
    assert core.psi == pytest.approx(psi_eq, abs=1e-8)
    assert core.phi == pytest.approx(phi_eq, abs=2e-6)


def test_energy_is_conserved_without_damping_spring_and_input() -> None:
    parameters = DEFAULTS.plant.replace(c_phi=0.0, c_psi=0.0, k_phi=0.0)
    config = PlantConfig(parameters=parameters, thrust_scale_main=0.0, thrust_scale_tail=0.0,
                         encoder_counts=0, phi_0=0.2, dphi_0=1.5, psi_0=0.3, dpsi_0=-0.8)
    core = PlantCore(config)
    model = TrasModel(parameters)
    e0 = model.energy(core.phi, core.dphi, core.psi, core.dpsi)
    worst = 0.0
    for _ in range(20):
        run(core, 1.0)
        worst = max(worst, abs(model.energy(core.phi, core.dphi, core.psi, core.dpsi) - e0) / abs(e0))
    assert worst < 1e-8
    assert abs(core.dphi - 1.5) > 0.01  # the coupling really exchanged energy between the axes


def test_jacobian_matches_finite_differences() -> None:
    x = (0.3, -0.7, 0.25, 0.4, 0.01, -0.02)
    forces = (0.2, 0.3)
    rows = MODEL.jacobian_extended(*x[:4], *forces, *x[4:])
    for j in range(6):
        h = 1e-6
        up, down = list(x), list(x)
        up[j] += h
        down[j] -= h
        fu = MODEL.accelerations(*up[:4], *forces, *up[4:])
        fd = MODEL.accelerations(*down[:4], *forces, *down[4:])
        for i in range(2):
            assert rows[i][j] == pytest.approx((fu[i] - fd[i]) / (2 * h), rel=1e-7, abs=1e-9)


def test_rotor_lag_is_first_order() -> None:
    tau = 0.65
    core = PlantCore(PlantConfig(tau_main=tau, encoder_counts=0))
    F_start = core.F_psi
    core.u_main = 0.5
    F_end = VENDOR_TABLES.main.force_at(0.5)
    for k in range(1, 2001):
        core.advance(1e-3)
        if k % 250 == 0:
            expected = F_end + (F_start - F_end) * math.exp(-k * 1e-3 / tau)
            assert core.F_psi == pytest.approx(expected, abs=1e-12)


def test_any_step_size_gives_the_same_trajectory() -> None:
    """Held inputs, steps of 1 ms against irregular steps: the integration does not depend on the step."""
    reference, irregular = PlantCore(PlantConfig(encoder_counts=0)), PlantCore(PlantConfig(encoder_counts=0))
    for core in (reference, irregular):
        core.u_main, core.u_tail = 0.45, 0.2
    run(reference, 3.0)
    steps = [0.0007, 0.0013, 0.0021, 0.0004, 0.0035] * 375  # 3.0 s in all
    for h in steps:
        irregular.advance(h)
    assert sum(steps) == pytest.approx(3.0, abs=1e-12)
    assert irregular.psi == pytest.approx(reference.psi, abs=1e-9)
    assert irregular.phi == pytest.approx(reference.phi, abs=1e-9)


@pytest.mark.slow
def test_encoder_quantises_and_adds_seeded_noise() -> None:
    q = 2 * math.pi / 4096
    core = PlantCore(PlantConfig(noise_std_phi=2e-3, noise_std_psi=1e-3, noise_seed=7))
    core.u_main = 0.35
    errors_phi, errors_psi = [], []
    for _ in range(20000):
        core.advance(1e-3)
        assert core.phi_m / q == pytest.approx(round(core.phi_m / q), abs=1e-9)
        errors_phi.append(core.phi_m - core.phi)
        errors_psi.append(core.psi_m - core.psi)
    for errors, sigma in ((errors_phi, 2e-3), (errors_psi, 1e-3)):
        mean = sum(errors) / len(errors)
        std = math.sqrt(sum((e - mean) ** 2 for e in errors) / len(errors))
        assert abs(mean) < 4 * sigma / math.sqrt(len(errors)) + q / 50
        assert std == pytest.approx(math.sqrt(sigma**2 + q**2 / 12), rel=0.03)
    again = PlantCore(PlantConfig(noise_std_phi=2e-3, noise_std_psi=1e-3, noise_seed=7))
    again.u_main = 0.35
    for _ in range(20000):
        again.advance(1e-3)
    assert (again.phi_m, again.psi_m) == (core.phi_m, core.psi_m)


def test_ideal_sensor_reads_the_true_angles() -> None:
    core = PlantCore(PlantConfig(encoder_counts=0))
    core.u_main, core.u_tail = 0.4, 0.3
    run(core, 1.0)
    assert (core.phi_m, core.psi_m) == (core.phi, core.psi)


@pytest.mark.parametrize(("field", "value", "words"), [
    ("m_m", -0.3, "m_m = -0.3"), ("J_x", -1e-3, "J_x = -0.001"), ("g", float("nan"), "g = nan"),
])
def test_impossible_parameters_are_named(field: str, value: float, words: str) -> None:
    config = PlantConfig(parameters=DEFAULTS.plant.replace(**{field: value}))
    assert any(words in problem for problem in config.problems())
