"""The tuning targets on the paper scenario (60 s, controller on at 5 s), in a plain-Python loop at 1 ms.

Steady state is every sample after t_on outside [move start, move end + 3 s] of every move of either axis;
the rest after t_on is transient. The paper reports at most 0.02 rad steady-state error on both axes and
0.25 rad (azimuth) and 0.1 rad (pitch) transient error; the controller must stay within half of those on
the nominal plant and on a perturbed one. ``docs/controller-design.md`` quotes these numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from fmu_controller.controller import ControllerConfig, ControllerCore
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
    log = np.empty((n, 4))
    for k in range(n):
        if disturbance is not None and t[k] >= disturbance[0]:
            plant.tau_dist_phi, plant.tau_dist_psi = disturbance[1:]
        core.sample(t[k], plant.phi_m, plant.psi_m)
        log[k] = (plant.phi - core.phi_ref, plant.psi - core.psi_ref, core.u_main, core.u_tail)
        plant.u_main, plant.u_tail = core.u_main, core.u_tail
        plant.advance(TS)
    on = t >= config.t_on
    steady = on.copy()
    for move in config.phi_moves + config.psi_moves:
        if move.used:
            steady &= (t < move.start) | (t > move.end + 3.0)
    transient = on & ~steady
    error = np.abs(log[:, :2])
    pwm_steps = np.diff(log[on, 2:], axis=0)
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
