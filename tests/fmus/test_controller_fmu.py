"""TrasController.fmu through fmpy: interface, sampling, bad input, state, reset, and the closed loop with
TrasPlant.fmu in the same process."""

from __future__ import annotations

import math
import re
import warnings
import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu
from fmu_checks import continuations_from_saved_state

from cosim.run.fmu_instance import FMI2_DISCARD, FMI2_ERROR, FMI2_OK, FMI2_WARNING, FmuInstance
from fmu_controller.controller import (
    MAX_COVARIANCE,
    MAX_SAMPLES_PER_STEP,
    MAX_THRUST_MAP_POINTS,
    MIN_SAMPLE_TIME,
    ControllerConfig,
    ControllerCore,
    check_sample_count,
)
from fmu_plant.model.refusals import StepRefused
from fmu_plant.plant import PlantConfig, PlantCore

OUTPUTS = list(ControllerCore.OUTPUTS)
TS = 1e-3
REST = -0.4910859  # the beam's rest pitch (rad)


@pytest.fixture
def controller(controller_fmu: Path):
    instance = FmuInstance(controller_fmu, "controller")
    yield instance
    instance.close()


def start(instance: FmuInstance, values: dict | None = None, phi_m: float = 0.0, psi_m: float = REST) -> None:
    instance.initialize(0.0, None, {"phi_m": phi_m, "psi_m": psi_m} | (values or {}))
    instance.exit_initialization()


def measurements(k: int) -> tuple[float, float]:
    """A synthetic encoder signal, held for 10 ms at a time."""
    t = 0.01 * (k // 10)
    return 0.05 * math.sin(1.7 * t), REST + 0.1 * (1.0 - math.cos(0.9 * t))


def trajectory(instance: FmuInstance, first: int, last: int, per_step: int = 1) -> list[tuple[float, ...]]:
    """Samples first..last-1 in steps of ``per_step`` samples; the outputs after each step."""
    port = instance.real_port(OUTPUTS)
    rows = []
    for k in range(first, last, per_step):
        instance.set(dict(zip(("phi_m", "psi_m"), measurements(k), strict=True)))
        assert instance.do_step(k * TS, per_step * TS) == FMI2_OK
        port.read()
        rows.append(tuple(port.values))
    return rows


def test_validates_clean(controller_fmu: Path) -> None:
    assert validate_fmu(str(controller_fmu)) == []


def test_the_controller_fmu_carries_no_module_of_the_plant_fmu(controller_fmu: Path, plant_fmu: Path) -> None:
    """Of fmu_plant, the controller carries the physics and the slave base (model/, fmi/) and nothing else;
    the plant FMU's own modules (plant, actuators, slave) are only in the plant FMU."""
    def package_files(fmu: Path) -> set[str]:
        with zipfile.ZipFile(fmu) as archive:
            return {name.removeprefix("resources/") for name in archive.namelist()
                    if name.startswith("resources/fmu_plant/")}

    controller, plant = package_files(controller_fmu), package_files(plant_fmu)
    plant_only = {"fmu_plant/plant.py", "fmu_plant/actuators.py", "fmu_plant/slave.py"}
    assert plant_only <= plant and not plant_only & controller
    assert {"fmu_plant/model/tras_model.py", "fmu_plant/fmi/slave_base.py",
            "fmu_plant/model/data/parameters.toml"} <= controller
    assert all(name == "fmu_plant/__init__.py" or name.startswith(("fmu_plant/model/", "fmu_plant/fmi/"))
               for name in controller), sorted(controller)


def test_model_description_declares_what_the_issue_asks(controller: FmuInstance) -> None:
    md = controller.model_description
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    for v in md.modelVariables:
        assert v.variability is not None and v.description, v.name
        if v.type == "Real":
            assert v.unit, v.name
    assert {u.variable.name: u.dependencies for u in md.outputs} == {name: [] for name in OUTPUTS}
    initial = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert initial["phi_hat"] == initial["phi_ref"] == {"phi_m"}
    assert initial["psi_hat"] == initial["psi_ref"] == {"psi_m"}
    assert initial["u_main"] == initial["z_psi_hat"] == set()
    units = {v.name: v.unit for v in md.modelVariables}
    assert (units["alpha_phi1"], units["alpha_psi0"], units["eta_psi"], units["epsilon_phi"]) == (
        "1/s", "1/s2", "rad/s2", "rad/s")
    assert (units["q_dphi"], units["q_z_psi"], units["r_phi"], units["p0_psi"]) == (
        "(rad/s)2", "(N.m)2", "rad2", "rad2")
    config = ControllerConfig()
    for name in ("t_on", "T_s", "alpha_phi1", "eta_psi", "q_z_phi", "m_m", "c_psi"):
        expected = getattr(config.parameters, name) if name in ("m_m", "c_psi") else getattr(config, name)
        assert float(controller.variable(name).start) == expected
    assert float(controller.variable("psi_move2_target").start) == config.psi_moves[1].target
    assert float(controller.variable("phi_move6_duration").start) == 0.0


def test_exit_initialization_starts_the_ekf_at_the_measurement(controller: FmuInstance) -> None:
    start(controller, phi_m=0.12, psi_m=-0.3)
    assert controller.get(["phi_hat", "psi_hat", "phi_ref", "psi_ref", "dphi_hat", "u_main"]) == [
        0.12, -0.3, 0.12, -0.3, 0.0, 0.0]


def test_a_multi_sample_step_equals_single_samples_with_held_measurements(controller_fmu: Path) -> None:
    single, multi = FmuInstance(controller_fmu, "single"), FmuInstance(controller_fmu, "multi")
    try:
        for instance in (single, multi):
            start(instance, {"t_on": 0.2}, *measurements(0))
        one_by_one = trajectory(single, 0, 600)
        in_tens = trajectory(multi, 0, 600, per_step=10)
        assert in_tens == one_by_one[9::10]  # bit-identical, across the activation at 0.2 s
        assert len({row[0] for row in in_tens}) > 30  # the PWM really moves
    finally:
        single.close()
        multi.close()


UNEVEN_STEPS = (1.5e-3, 0.5e-3, 3e-3, 0.2e-3, 4.8e-3)
"""Communication steps (s) that tile every 10 ms: with 2, 0, 3, 1 and 4 grid samples inside them."""


def test_any_step_size_runs_the_grid_samples_inside_it(controller_fmu: Path) -> None:
    """After each uneven step the outputs are those of the last grid sample inside it (held when there is
    none), bit-identical to stepping at every sample with the same measurements."""
    single, uneven = FmuInstance(controller_fmu, "single"), FmuInstance(controller_fmu, "uneven")
    try:
        for instance in (single, uneven):
            start(instance, {"t_on": 0.2}, *measurements(0))
        one_by_one = trajectory(single, 0, 600)
        port = uneven.real_port(OUTPUTS)
        t, compared = 0.0, 0
        for block in range(60):
            uneven.set(dict(zip(("phi_m", "psi_m"), measurements(10 * block), strict=True)))
            for h in UNEVEN_STEPS:
                assert uneven.do_step(t, h) == FMI2_OK
                t += h  # the clock added up, as the Compliance Checker and ECOS do
                port.read()
                assert tuple(port.values) == one_by_one[math.ceil(t / TS - 1e-6) - 1]
                compared += 1
        assert compared == 300 and len({row[0] for row in one_by_one}) > 30  # the PWM really moves
    finally:
        single.close()
        uneven.close()


@pytest.mark.parametrize("name", ["phi_m", "psi_m"])
def test_a_nan_measurement_is_discarded_naming_the_variable(controller: FmuInstance, name: str) -> None:
    start(controller)
    controller.set({name: float("nan")})
    assert controller.do_step(0.0, TS) == FMI2_DISCARD
    assert f"input {name} = nan" in controller.last_problem()


@pytest.mark.parametrize(("name", "value"), [
    ("eta_phi", -1.0), ("epsilon_psi", 0.0), ("T_s", 0.0), ("r_psi", -1e-6), ("q_z_phi", float("inf")),
    ("psi_move2_target", 1.2), ("phi_move3_start", 30.0), ("l_t", -0.2), ("thrust_map_points", 1),
    ("T_s", 1e-300), ("thrust_map_points", 2147483647), ("p0_dphi", 1e300), ("q_phi", 1e300),
    ("c_phi", 1e300), ("c_psi", 1e300), ("k_phi", 1e300), ("k_psi", 1e300), ("g", 1e300),
])
def test_a_bad_parameter_is_reported_at_exit_initialization(controller: FmuInstance, name: str,
                                                            value: float) -> None:
    controller.initialize(0.0, None, {name: value})
    assert controller.fmu.dll.fmi2ExitInitializationMode(controller.component) == FMI2_ERROR
    assert f"{name} = {value!r}" in controller.last_problem()
    assert controller.do_step(0.0, TS) == FMI2_ERROR
    assert controller.last_problem() == "fmi2DoStep: not allowed in state Error"


def test_the_declared_limits_are_the_enforced_ones(controller: FmuInstance) -> None:
    declared = {v.name: (v.min, v.max) for v in controller.model_description.modelVariables}
    assert declared["T_s"] == (repr(MIN_SAMPLE_TIME), None) and declared["thrust_map_points"] == ("2", "10001")
    assert declared["q_dpsi"] == ("0.0", repr(MAX_COVARIANCE))
    start(controller, {"thrust_map_points": MAX_THRUST_MAP_POINTS, "p0_phi": MAX_COVARIANCE, "T_s": 1.0})
    assert controller.do_step(0.0, 3.0) == FMI2_OK  # the limits themselves are allowed
    check_sample_count(TS * MAX_SAMPLES_PER_STEP, TS)
    with pytest.raises(StepRefused, match="MAX_SAMPLES_PER_STEP = 100000"):
        check_sample_count(TS * (MAX_SAMPLES_PER_STEP + 1), TS)


def test_a_step_holding_too_many_samples_is_refused_at_once_naming_the_limit(controller: FmuInstance) -> None:
    start(controller)
    assert controller.do_step(0.0, 1e300) == FMI2_DISCARD  # it filled the memory with sample times
    assert controller.last_problem() == ("communicationStepSize = 1e+300 s holds 1e+303 samples of T_s = 0.001 s: "
                                         "more than MAX_SAMPLES_PER_STEP = 100000 per step")


def test_an_estimate_that_diverges_inside_a_multi_sample_step_is_named_too(controller: FmuInstance) -> None:
    """Steps of 5 samples: the estimate is NaN before the step ends and reaches the thrust tables."""
    start(controller, {"t_on": 0.0})
    controller.set({"phi_m": 1e300})
    statuses = [controller.do_step(0.0, 5 * TS)]
    while statuses[-1] == FMI2_OK and len(statuses) < 3:
        statuses.append(controller.do_step(len(statuses) * 5 * TS, 5 * TS))
    assert statuses[-1] == FMI2_DISCARD
    assert "the EKF estimate diverged" in controller.last_problem(), controller.last_problem()


def test_a_diverging_estimate_is_discarded_naming_it_without_numpy_warnings(controller: FmuInstance) -> None:
    start(controller)
    controller.set({"phi_m": 1e200})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        statuses = [controller.do_step(k * TS, TS) for k in range(3)]
    assert statuses == [FMI2_OK, FMI2_OK, FMI2_DISCARD]
    assert [str(w.message) for w in caught] == []  # overflow in the EKF's matrix products printed warnings
    assert re.fullmatch(r"output \w+_hat = (nan|-?inf) at t = 0.003 s: the EKF estimate diverged, with the encoder "
                        r"inputs phi_m = 1e\+200 rad and psi_m = -0.491086 rad held over the step",
                        controller.last_problem()), controller.last_problem()


@pytest.mark.parametrize("design", [{}, {"rotor_model": 1, "use_tachometers": False}],
                         ids=["static-thrust", "speed-loops-on-the-rotor-model"])
def test_state_restore_and_serialization_continue_bit_identically(controller: FmuInstance, design: dict) -> None:
    start(controller, {"t_on": 0.3} | design, *measurements(0))
    trajectory(controller, 0, 1000)
    first, again, from_bytes = continuations_from_saved_state(controller, lambda: trajectory(controller, 1000, 2000))
    assert first == again == from_bytes


def test_reset_brings_back_the_initial_behaviour(controller: FmuInstance) -> None:
    start(controller, {"t_on": 0.1}, *measurements(0))
    first = trajectory(controller, 0, 500)
    controller.reset()
    start(controller, {"t_on": 0.1}, *measurements(0))
    assert trajectory(controller, 0, 500) == first


def test_near_pi_over_2_the_fmu_warns_once_and_stays_bounded(controller: FmuInstance) -> None:
    start(controller, {"t_on": 0.0, "use_reference_inputs": True}, psi_m=1.2)
    port = controller.real_port(OUTPUTS)
    for k in range(300):
        psi = min(1.2 + 0.002 * k, math.pi / 2)
        controller.set({"psi_m": psi, "psi_ref_in": psi, "phi_ref_in": 0.05})
        assert controller.do_step(k * TS, TS) == FMI2_OK
        port.read()
        assert all(math.isfinite(v) for v in port.values) and abs(port.values[0]) <= 1.0
    warnings = [m for m in controller.messages if m.status == FMI2_WARNING]
    assert len(warnings) == 1 and "cos_psi_min = 0.25" in warnings[0].text
    assert controller.get(["phi_ref"]) == [0.05]


def _python_loop(config: ControllerConfig, seconds: float) -> list[tuple[float, ...]]:
    """The reference closed loop: ControllerCore, then PlantCore with the fresh PWM (Gauss-Seidel)."""
    plant = PlantCore(PlantConfig())
    core = ControllerCore(config, plant.phi_m, plant.psi_m)
    rows = []
    for k in range(round(seconds / TS)):
        core.sample(k * TS, plant.phi_m, plant.psi_m)
        plant.u_main, plant.u_tail = core.u_main, core.u_tail
        plant.advance(TS)
        rows.append((plant.phi, plant.psi, core.u_main, core.u_tail, core.psi_hat, core.psi_ref))
    return rows


@pytest.mark.slow
def test_both_fmus_close_the_loop_in_one_process_like_the_python_loop(plant_fmu: Path,
                                                                      controller_fmu: Path) -> None:
    seconds, t_on = 8.0, 1.0
    plant, controller = FmuInstance(plant_fmu, "plant"), FmuInstance(controller_fmu, "controller")
    try:
        plant.initialize(0.0, None, {})
        plant.exit_initialization()
        controller.initialize(0.0, None, {"t_on": t_on})
        measured = plant.real_port(["phi_m", "psi_m"])
        measured.read()
        to_controller = controller.real_port(["phi_m", "psi_m"])
        to_controller.values[:] = measured.values
        to_controller.write()
        controller.exit_initialization()
        pwm = controller.real_port(["u_main", "u_tail", "psi_hat", "psi_ref"])
        to_plant = plant.real_port(["u_main", "u_tail"])
        true_state = plant.real_port(["phi", "psi"])
        rows = []
        for k in range(round(seconds / TS)):
            t = k * TS
            assert controller.do_step(t, TS) == FMI2_OK
            pwm.read()
            to_plant.values[:] = pwm.values[:2]
            to_plant.write()
            assert plant.do_step(t, TS) == FMI2_OK
            measured.read()
            to_controller.values[:] = measured.values
            to_controller.write()
            true_state.read()
            rows.append((*true_state.values, *pwm.values))
        assert controller.problems() == [] and plant.problems() == []
    finally:
        controller.close()
        plant.close()
    expected = _python_loop(ControllerConfig(t_on=t_on), seconds)
    assert rows == expected
    assert rows[-1][1] > REST + 0.3 and rows[-1][2] > 0.2  # the first pitch move (6 s to 10 s) is under way
