"""The tuning targets on the paper scenario (60 s, controller on at 5 s), in a plain-Python loop at 1 ms.

Steady state is the reports' (:func:`cosim.metrics.steady_state_mask`): both references constant for 3 s, the
activation at t_on counting as a change; the rest after t_on is transient. The paper reports at most
0.02 rad steady-state error on both axes and 0.25 rad (azimuth) and 0.1 rad (pitch) transient error; the
controller must stay within half of those on the nominal plant and on a perturbed one.
``docs/controller-design.md`` quotes these numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from cosim.analysis.metrics import steady_state_mask
from fmu_controller.controller import PAPER_PHI_MOVES, PAPER_PSI_MOVES, ControllerConfig, ControllerCore
from fmu_controller.reference import ReferenceGenerator
from fmu_plant.model.parameters import DEFAULTS
from fmu_plant.plant import PlantConfig, PlantCore

pytestmark = pytest.mark.slow  # closes the loop over whole scenarios in Python

TS = DEFAULTS.sample_time
DURATION = 60.0


def robust_plant() -> PlantConfig:
    """Masses and beam inertias +10 % (so inertias and gravity torques +10 %), dampings +10 %, thrust -10 %,
    1 mrad Gaussian encoder noise on top of the 4096-count quantisation."""
    p = DEFAULTS.plant
    parameters = p.replace(**{name: 1.1 * getattr(p, name)
                              for name in ("m_m", "m_t", "m_cw", "J_x", "J_z", "c_phi", "c_psi")})
    return PlantConfig(parameters=parameters, thrust_scale_main=0.9, thrust_scale_tail=0.9,
                       noise_std_phi=1e-3, noise_std_psi=1e-3, noise_seed=1)


DISTURBANCE = (30.0, 0.02, 0.02)
"""The robust case's torque step: time (s) and torques on the azimuth and the pitch (N.m)."""


@dataclass(frozen=True)
class Tracking:
    """Largest tracking errors (rad) and PWM roughness: the std of the sample-to-sample PWM change."""

    steady_phi: float
    steady_psi: float
    transient_phi: float
    transient_psi: float
    pwm_step_std_main: float
    pwm_step_std_tail: float


def closed_loop(plant_config: PlantConfig, disturbance: tuple[float, float, float] | None) -> Tracking:
    """Controller sample, then the plant advanced by T_s with the fresh PWM (Gauss-Seidel)."""
    config = ControllerConfig()
    plant = PlantCore(plant_config)
    core = ControllerCore(config, plant.phi_m, plant.psi_m)
    n = round(DURATION / TS)
    t = np.arange(n) * TS
    log = np.empty((n, 6))
    for k in range(n):
        if disturbance is not None and t[k] >= disturbance[0]:
            plant.tau_dist_phi, plant.tau_dist_psi = disturbance[1:]
        core.sample(t[k], plant.phi_m, plant.psi_m)
        log[k] = (plant.phi - core.phi_ref, plant.psi - core.psi_ref, core.u_main, core.u_tail, core.phi_ref,
                  core.psi_ref)
        plant.u_main, plant.u_tail = core.u_main, core.u_tail
        plant.advance(TS)
    on = t >= config.t_on
    steady = steady_state_mask(t, [log[:, 4], log[:, 5]], config.t_on)
    transient = on & ~steady
    error = np.abs(log[:, :2])
    pwm_steps = np.diff(log[on, 2:4], axis=0)
    return Tracking(*error[steady].max(axis=0), *error[transient].max(axis=0), *pwm_steps.std(axis=0))


@pytest.fixture(scope="module")
def nominal() -> Tracking:
    return closed_loop(PlantConfig(), None)


@pytest.fixture(scope="module")
def robust() -> Tracking:
    return closed_loop(robust_plant(), DISTURBANCE)


@pytest.mark.parametrize("case", ["nominal", "robust"])
def test_tracking_errors_are_within_half_the_papers(case: str, request: pytest.FixtureRequest) -> None:
    result: Tracking = request.getfixturevalue(case)
    assert result.steady_phi < 0.01 and result.steady_psi < 0.01
    assert result.transient_phi < 0.125 and result.transient_psi < 0.05


@pytest.mark.parametrize("case", ["nominal", "robust"])
def test_the_pwm_does_not_chatter(case: str, request: pytest.FixtureRequest) -> None:
    """A sign-switching law would move the PWM by about 0.1 per sample; the boundary layer keeps it small."""
    result: Tracking = request.getfixturevalue(case)
    assert result.pwm_step_std_main < 0.005 and result.pwm_step_std_tail < 0.01


def test_the_nominal_plant_tracks_to_about_an_encoder_count(nominal: Tracking) -> None:
    count = 2 * np.pi / DEFAULTS.encoder_counts
    assert max(nominal.steady_phi, nominal.steady_psi, nominal.transient_phi, nominal.transient_psi) < count


def test_the_steady_windows_are_the_design_notes() -> None:
    """docs/controller-design.md: 27-31 s, 41-42 s and 57-60 s, 8 s in all (the reports' 8.0 s); the single
    samples at 20 s and 50 s, where a move starts exactly 3 s after the last ended, add 2 ms."""
    reference = ReferenceGenerator(PAPER_PHI_MOVES, PAPER_PSI_MOVES)
    reference.start(0.0, -0.491)
    t = np.arange(round(DURATION / TS) + 1) * TS
    phi, _, _, psi, _, _ = np.array([reference.evaluate(time) for time in t]).T
    steady = steady_state_mask(t, [phi, psi], ControllerConfig().t_on)
    edges = np.flatnonzero(np.diff(np.r_[0, steady.astype(int), 0]))
    windows = [(round(t[a], 3), round(t[b - 1], 3)) for a, b in zip(edges[::2], edges[1::2], strict=True)]
    assert [w for w in windows if w[1] - w[0] >= 0.5] == [(27.0, 31.0), (41.0, 42.0), (57.0, 60.0)]
    assert [w for w in windows if w[1] - w[0] < 0.5] == [(20.0, 20.0), (50.0, 50.0)]
    assert round(np.count_nonzero(steady[:-1]) * TS, 1) == 8.0
