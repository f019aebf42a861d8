"""The vendor's rotor model (rotor_model = 1) against analytic facts and an independent integration."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmu_checks import open_loop
from reference_plant import reference_plant

from cosim.run.fmu_instance import FmuInstance
from fmu_controller.controller import ControllerConfig
from fmu_plant.model.parameters import DEFAULTS, PARAMETERS_FILE, ROTOR_DEFAULTS, ROTORS_FILE
from fmu_plant.model.rotor import RotorDynamics
from fmu_plant.model.thrust import VENDOR_TABLES
from fmu_plant.model.tras_model import TrasModel
from fmu_plant.plant import PlantConfig, PlantCore

ROTORS = {"main": RotorDynamics(VENDOR_TABLES.main, ROTOR_DEFAULTS.K_main),
          "tail": RotorDynamics(VENDOR_TABLES.tail, ROTOR_DEFAULTS.K_tail)}
PWMS = (-0.83, -0.4, -0.05, 0.0, 0.05, 0.137, 0.3, 0.55, 0.8, 0.96)


def settle(rotor: RotorDynamics, u: float, w: float, seconds: float, h: float = 1e-4) -> float:
    """The rotor's speed (rpm) after ``seconds`` under PWM ``u``, by RK4 in steps of ``h``."""
    for _ in range(round(seconds / h)):
        k1 = rotor.rate_and_thrust(u, w)[0]
        k2 = rotor.rate_and_thrust(u, w + 0.5 * h * k1)[0]
        k3 = rotor.rate_and_thrust(u, w + 0.5 * h * k2)[0]
        k4 = rotor.rate_and_thrust(u, w + h * k3)[0]
        w += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return w


@pytest.mark.slow
@pytest.mark.parametrize("name", ["main", "tail"])
@pytest.mark.parametrize("u", PWMS)
def test_the_speed_settles_at_the_static_speed_of_the_pwm(name: str, u: float) -> None:
    rotor = ROTORS[name]
    target = rotor.static_speed(u)
    for start in (0.0, -3000.0, 3000.0):  # from rest, and from either side; the slowest lag is 1.75 s
        assert settle(rotor, u, start, 30.0, h=2e-3) == pytest.approx(target, abs=0.01)
    assert rotor.rate_and_thrust(u, target)[0] == pytest.approx(0.0, abs=1e-9)  # an equilibrium


@pytest.mark.parametrize("name", ["main", "tail"])
def test_the_thrust_at_the_static_speed_is_the_thrust_table(name: str) -> None:
    rotor, table = ROTORS[name], getattr(VENDOR_TABLES, name)
    for u in [*table.u, *np.linspace(-1.0, 1.0, 397)]:
        assert rotor.thrust(rotor.static_speed(u)) == pytest.approx(table.force_at(u), abs=1e-12)


@pytest.mark.parametrize("name, u_low, u_high", [("main", 0.28, 0.295), ("main", 0.05, 0.07), ("tail", 0.61, 0.62)])
def test_a_small_step_is_a_first_order_lag_with_the_linearised_time_constant(name: str, u_low: float,
                                                                              u_high: float) -> None:
    """Within one table segment the rotor is exactly linear: its step response is 1 - exp(-t / tau) with
    tau = 1 / (K du_ss/dw) = (dw_ss/du) / K."""
    rotor = ROTORS[name]
    u = 0.5 * (u_low + u_high)
    tau = rotor.time_constant(u)
    w0, w1 = rotor.static_speed(u_low), rotor.static_speed(u_high)
    # The time the speed needs to cover 1 - 1/e of the step, found by stepping finely.
    h, w, t = 1e-4, w0, 0.0
    while (w - w0) < (1.0 - math.exp(-1.0)) * (w1 - w0):
        w, t = settle(rotor, u_high, w, h, h), t + h
    assert t == pytest.approx(tau, rel=0.02)


def test_the_linearised_lags_are_the_vendors() -> None:
    """The lags quoted for INTECO's model, 1 / (K du_ss/dw) with the slope of the table across a node (each
    table segment has its own, :meth:`RotorDynamics.time_constant`): main rotor about 1.5 s at u = 0.05, 0.68 s
    near hover (u = 0.3), 0.32 s at u = 0.8; tail rotor from 0.27 s down to 0.15 s."""
    def lag(name: str, u: float, du: float = 0.025) -> float:
        rotor = ROTORS[name]
        return (rotor.static_speed(u + du) - rotor.static_speed(u - du)) / (2.0 * du) / rotor.K

    assert lag("main", 0.3) == pytest.approx(0.68, rel=0.02)
    assert lag("main", 0.05) == pytest.approx(1.5, rel=0.05)
    assert lag("main", 0.8) == pytest.approx(0.32, rel=0.05)
    assert lag("tail", 0.05) == pytest.approx(0.27, rel=0.02)
    assert 0.11 < min(lag("tail", u) for u in np.arange(0.05, 0.96, 0.05)) < 0.16


def test_the_packaged_rotor_constants_are_the_vendors() -> None:
    assert (ROTOR_DEFAULTS.K_main, ROTOR_DEFAULTS.K_tail) == (6100.0, 37000.0)
    assert (ROTOR_DEFAULTS.k_react_main, ROTOR_DEFAULTS.k_react_tail) == (0.01782, 0.004175)
    assert ROTORS_FILE.parent == PARAMETERS_FILE.parent


def test_reaction_torques_act_on_the_other_axis_with_the_vendors_signs() -> None:
    """At rest, level, with the tail rotor off: the main motor's PWM turns the azimuth by
    k_react_main u cos(psi) / J_phi, and the tail motor's PWM pitches by k_react_tail u / J_psi."""
    model = TrasModel(DEFAULTS.plant)
    for psi in (0.0, 0.4):
        core = PlantCore(PlantConfig(rotor_model=1, encoder_counts=0, psi_0=psi))
        core.u_main, core.u_tail = -0.6, 0.0  # negative: the main rotor's thrust pulls the pitch down, not up
        # Both rotors where their thrust is zero: only the reaction torques act at first.
        core.actuator_tail, core.actuator_main = VENDOR_TABLES.tail.speed_for(0.0), VENDOR_TABLES.main.speed_for(0.0)
        h = 1e-4
        core.advance(h)
        ddphi = 2.0 * core.phi / h**2
        assert ddphi == pytest.approx(ROTOR_DEFAULTS.k_react_main * -0.6 * math.cos(psi) / model.J_phi(psi), rel=1e-3)
    core = PlantCore(PlantConfig(rotor_model=1, encoder_counts=0, psi_0=model.rest_pitch()))
    core.u_tail = 0.7
    core.actuator_tail, core.actuator_main = VENDOR_TABLES.tail.speed_for(0.0), VENDOR_TABLES.main.speed_for(0.0)
    core.advance(1e-4)
    assert 2.0 * (core.psi - model.rest_pitch()) / 1e-8 == pytest.approx(
        ROTOR_DEFAULTS.k_react_tail * 0.7 / model.J_psi, rel=1e-3)


def test_rotor_model_zero_reports_the_static_speed_of_the_pwm() -> None:
    core = PlantCore(PlantConfig(encoder_counts=0))
    for u_main, u_tail in ((0.3, -0.2), (1.4, -1.7)):
        core.u_main, core.u_tail = u_main, u_tail
        core.advance(1e-3)
        assert core.omega_main == VENDOR_TABLES.main.speed_at(min(u_main, 1.0))
        assert core.omega_tail == VENDOR_TABLES.tail.speed_at(max(u_tail, -1.0))


@pytest.mark.parametrize("values, words", [
    ({"rotor_model": 1, "tau_main": 0.65}, "tau_main = 0.65: a first-order thrust lag belongs to rotor_model = 0"),
    ({"rotor_model": 2}, "rotor_model = 2: must be one of 0"),
    ({"rotor_model": 1, "rotor_constants": replace(ROTOR_DEFAULTS, K_tail=0.0)}, "K_tail = 0.0: must be positive"),
    ({"rotor_constants": replace(ROTOR_DEFAULTS, k_react_main=math.inf)}, "k_react_main = inf: must be finite"),
    ({"rotor_model": 1, "rotor_constants": replace(ROTOR_DEFAULTS, K_main=1e12)},
     "K_main = 1000000000000.0: the rotor's shortest lag, 1.04e-09 s, is too short for the plant's RK4"),
    ({"rotor_model": 1, "max_substep": 0.5}, "K_tail = 37000.0: the rotor's shortest lag, 0.071 s, is too short"),
])
def test_impossible_rotor_settings_are_named(values: dict, words: str) -> None:
    problems = PlantConfig(**values).problems()
    assert any(words in problem for problem in problems), problems


def test_the_controllers_rotor_model_refuses_gains_its_sample_cannot_follow() -> None:
    fast = replace(ROTOR_DEFAULTS, K_tail=1e9)
    assert ControllerConfig(rotor_model=0, rotor_constants=fast).problems() == []  # unused by that design
    problems = ControllerConfig(rotor_model=1, rotor_constants=fast).problems()
    assert problems == ["K_tail = 1000000000.0: the rotor's shortest lag, 2.63e-06 s, is too short for the "
                        "controller's rotor model (explicit Euler, one step per sample) at T_s = 0.001 s (it needs "
                        "lags of at least 0.001 s)"]


@pytest.mark.slow
def test_the_plant_fmu_matches_an_independent_integration_of_the_vendors_model(plant_fmu: Path) -> None:
    def u_main(t):
        return 0.4 + 0.35 * math.sin(2 * math.pi * 0.3 * t)

    def u_tail(t):
        return 0.5 * math.sin(2 * math.pi * 0.2 * t + 0.5)

    step, t_end = 1e-3, 8.0
    reference = reference_plant(u_main, u_tail, step, t_end, rotor_speeds=True)
    plant = FmuInstance(plant_fmu, "plant")
    try:
        plant.initialize(0.0, None, {"encoder_counts": 0, "rotor_model": 1})
        plant.exit_initialization()
        rows = open_loop(plant, u_main, u_tail, step, t_end, ["phi", "psi", "omega_main", "omega_tail"])
    finally:
        plant.close()
    angle = np.abs(rows[:, :2] - reference[1:, [0, 2]]).max()
    speed = np.abs(rows[:, 2:] - reference[1:, [4, 5]]).max()
    assert angle <= 2e-7 and speed <= 1e-3  # RK4 at 1 ms on a piecewise-linear rotor model (5e-8 rad, 2e-4 rpm)
    assert np.ptp(reference[:, 0]) > 0.3 and np.ptp(reference[:, 2]) > 0.3  # a real excitation
    assert np.ptp(reference[:, 4]) > 1000.0 and np.ptp(reference[:, 5]) > 1000.0
