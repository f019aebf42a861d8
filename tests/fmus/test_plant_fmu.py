"""TrasPlant.fmu through fmpy: validation, an independent reference integration, state, reset, bad input."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
from fmu_checks import continuations_from_saved_state, open_loop
from reference_plant import reference_plant

from cosim.run.fmu_instance import FMI2_DISCARD, FMI2_ERROR, FMI2_OK, FmuInstance
from fmu_plant.model.parameters import PARAMETERS_FILE
from fmu_plant.model.thrust import VENDOR_TABLES
from fmu_plant.plant import MAX_SUBSTEPS, MIN_SUBSTEP, PlantConfig, PlantCore

OUTPUTS = ["phi_m", "psi_m", "phi", "dphi", "psi", "dpsi", "F_phi", "F_psi", "omega_main", "omega_tail"]


@pytest.fixture
def plant(plant_fmu: Path):
    instance = FmuInstance(plant_fmu, "plant")
    yield instance
    instance.close()


def start(instance: FmuInstance, values: dict | None = None) -> None:
    instance.initialize(0.0, None, values or {})
    instance.exit_initialization()


def test_validates_clean(plant_fmu: Path) -> None:
    assert validate_fmu(str(plant_fmu)) == []


def test_model_description_declares_what_the_issue_asks(plant: FmuInstance) -> None:
    md = plant.model_description
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    experiment = md.defaultExperiment
    assert tuple(map(float, (experiment.startTime, experiment.stopTime, experiment.stepSize))) == (0.0, 60.0, 1e-3)
    for v in md.modelVariables:
        assert v.variability is not None and v.description
        if v.type == "Real":
            assert v.unit, v.name
    assert {u.variable.name: u.dependencies for u in md.outputs} == {name: [] for name in OUTPUTS}
    phi_m = next(u for u in md.initialUnknowns if u.variable.name == "phi_m")
    assert "phi_0" in {d.name for d in phi_m.dependencies}
    assert float(plant.variable("psi_0").start) == pytest.approx(-0.4910859, abs=1e-7)
    assert int(plant.variable("encoder_counts").start) == 4096


@pytest.mark.slow
def test_open_loop_matches_an_independent_dop853_integration(plant: FmuInstance) -> None:
    def u_main(t):
        return 0.35 + 0.25 * math.sin(2 * math.pi * 0.4 * t)

    def u_tail(t):
        return 0.3 * math.sin(2 * math.pi * 0.25 * t + 0.5)

    step, t_end = 1e-3, 20.0
    reference = reference_plant(u_main, u_tail, step, t_end)
    start(plant, {"encoder_counts": 0})
    angles = open_loop(plant, u_main, u_tail, step, t_end, ["phi", "psi"])
    worst = np.abs(angles - reference[1:, [0, 2]]).max()
    assert worst <= 1e-8
    assert np.ptp(reference[:, 0]) > 0.5 and np.ptp(reference[:, 2]) > 0.5  # a real excitation


def test_simulates_in_fmpy_simulate_fmu_at_one_millisecond(plant_fmu: Path) -> None:
    result = simulate_fmu(str(plant_fmu), stop_time=2.0, step_size=1e-3, output_interval=1e-3,
                          start_values={"psi_0": 0.0, "encoder_counts": 0})
    assert len(result) == 2001
    assert np.all(np.diff(result["time"]) == pytest.approx(1e-3))
    assert result["psi"][-1] < -0.3  # without thrust the beam falls back towards its rest angle


def _trajectory(plant: FmuInstance, t0: float, t1: float) -> list[tuple[float, ...]]:
    port = plant.real_port(OUTPUTS)
    rows = []
    for k in range(round((t1 - t0) / 1e-3)):
        t = t0 + k * 1e-3
        plant.set({"u_main": 0.4 + 0.2 * math.sin(t), "u_tail": 0.2 * math.cos(0.7 * t)})
        assert plant.do_step(t, 1e-3) == FMI2_OK
        port.read()
        rows.append(tuple(port.values))
    return rows


@pytest.mark.slow
def test_state_restore_and_serialization_repeat_bit_identically(plant: FmuInstance) -> None:
    start(plant, {"noise_std_phi": 1e-3, "noise_std_psi": 2e-3, "noise_seed": 42, "tau_main": 0.3})
    _trajectory(plant, 0.0, 10.0)
    first, again, from_bytes = continuations_from_saved_state(plant, lambda: _trajectory(plant, 10.0, 20.0))
    assert first == again == from_bytes
    assert len({row[0] - row[2] for row in first}) > 100  # the noise really is in the saved state


def test_a_state_restored_in_initialisation_mode_continues_like_the_original(plant: FmuInstance,
                                                                            plant_fmu: Path) -> None:
    """setFMUstate of a stepping state into an instance that is in initialisation mode: the instance is then in
    the saved state's mode, and its outputs are the state's, not recomputed from start values."""
    start(plant, {"noise_std_phi": 1e-3, "noise_seed": 5})
    _trajectory(plant, 0.0, 0.2)
    fmu = plant.fmu
    serialized = fmu.serializeFMUstate(fmu.getFMUstate())
    first = _trajectory(plant, 0.2, 0.4)
    other = FmuInstance(plant_fmu, "other")
    try:
        other.fmu.setupExperiment(startTime=0.0)
        other.fmu.enterInitializationMode()
        other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(serialized))
        assert _trajectory(other, 0.2, 0.4) == first
    finally:
        other.close()


def test_reset_brings_back_the_initial_behaviour(plant: FmuInstance) -> None:
    start(plant, {"noise_std_phi": 1e-3, "noise_seed": 3})
    first = _trajectory(plant, 0.0, 2.0)
    plant.reset()
    start(plant, {"noise_std_phi": 1e-3, "noise_seed": 3})
    assert _trajectory(plant, 0.0, 2.0) == first


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_input_is_discarded_with_a_named_reason(plant: FmuInstance, value: float) -> None:
    start(plant)
    plant.set({"u_main": value})
    assert plant.do_step(0.0, 1e-3) == FMI2_DISCARD
    assert f"u_main = {value!r}" in plant.last_problem()


@pytest.mark.parametrize("step", [0.0, -1e-3, float("nan")])
def test_bad_step_size_is_discarded_with_a_named_reason(plant: FmuInstance, step: float) -> None:
    start(plant)
    assert plant.do_step(0.0, step) == FMI2_DISCARD
    assert f"communicationStepSize = {step!r}" in plant.last_problem()


@pytest.mark.parametrize(("name", "value"), [
    ("m_m", -0.31), ("J_x", -1.0), ("max_substep", 0.0), ("max_substep", 1e-300), ("noise_std_phi", 1e300),
    ("c_phi", 1e300), ("k_psi", 1e300), ("g", 1e300), ("l_t", 1e300),
])
def test_impossible_parameter_is_reported_at_initialisation(plant: FmuInstance, name: str, value: float) -> None:
    plant.initialize(0.0, None, {name: value})
    assert plant.fmu.dll.fmi2ExitInitializationMode(plant.component) == FMI2_ERROR
    assert f"{name} = {value!r}" in plant.last_problem()
    assert plant.do_step(0.0, 1e-3) == FMI2_ERROR
    assert plant.last_problem() == "fmi2DoStep: not allowed in state Error"


@pytest.mark.slow
def test_the_declared_limits_are_the_enforced_ones(plant: FmuInstance) -> None:
    declared = {v.name: (v.min, v.max) for v in plant.model_description.modelVariables}
    assert declared["max_substep"] == (repr(MIN_SUBSTEP), None) and MIN_SUBSTEP == 1e-6
    assert declared["noise_std_psi"] == ("0.0", repr(math.pi))
    plant.initialize(0.0, None, {"max_substep": MIN_SUBSTEP, "noise_std_psi": math.pi})
    plant.exit_initialization()  # the limits themselves are allowed
    assert plant.do_step(0.0, MIN_SUBSTEP * MAX_SUBSTEPS) == FMI2_OK


def test_a_step_needing_too_many_substeps_is_refused_at_once_naming_the_limit(plant: FmuInstance) -> None:
    start(plant)
    assert plant.do_step(0.0, 1e300) == FMI2_DISCARD  # it looped forever
    assert plant.last_problem() == ("communicationStepSize = 1e+300 s needs 1e+303 RK4 substeps of max_substep "
                                    "= 0.001 s: more than MAX_SUBSTEPS = 100000 per step")
    assert plant.do_step(0.0, 1e-3) == FMI2_OK  # nothing was integrated: the plant goes on


STATE = r"(phi|dphi|psi|dpsi|F_phi|F_psi|omega_tail|omega_main) = "
SPAN = r"from t = (\S+) s to (\S+) s"


@pytest.mark.parametrize(("values", "step", "reason"), [
    ({"tau_dist_phi": 1e4}, 1e-3, rf"the plant diverged in the step {SPAN}: {STATE}(-?inf|nan)\b.*"),
    ({"dphi_0": 1e200}, 1e-3, rf"the plant diverged in the step {SPAN}: dphi = 1e\+200 overflows \(ValueError: .*\)"),
    ({"tau_dist_psi": 1e4}, 0.1, rf"the plant diverged in the RK4 substep {SPAN}: {STATE}.*"),
    ({"tau_dist_phi": 1e4, "rotor_model": 1}, 1e-3, rf"the plant diverged in the step {SPAN}: {STATE}.*"),
])
def test_a_diverging_state_is_discarded_naming_the_state_and_the_time(plant: FmuInstance, values: dict, step: float,
                                                                     reason: str, capfd: pytest.CaptureFixture) -> None:
    inputs = {k: v for k, v in values.items() if k.startswith("tau")}
    start(plant, {k: v for k, v in values.items() if k not in inputs})
    plant.set(inputs)
    outputs = plant.real_port(OUTPUTS)
    for k in range(100):
        status = plant.do_step(k * step, step)
        if status != FMI2_OK:
            break
        outputs.read()
        last_good = list(outputs.values)
    assert status == FMI2_DISCARD
    found = re.fullmatch(reason, plant.last_problem())
    assert found, plant.last_problem()
    t0, t1 = float(found.group(1)), float(found.group(2))
    assert k * step - 1e-9 <= t0 < t1 <= (k + 1) * step + 1e-9 and t1 - t0 == pytest.approx(min(step, 1e-3), rel=1e-3)
    if k:  # the outputs stay those of the last step that was taken
        outputs.read()
        assert list(outputs.values) == last_good and all(map(math.isfinite, last_good))
    assert capfd.readouterr().err == ""


def test_the_encoders_quantise_any_finite_angle() -> None:
    core = PlantCore(PlantConfig(phi_0=1e306, psi_0=-3e307))  # round(phi / quantum) overflowed
    assert core.measure() == (1e306, -3e307)


def test_the_packaged_data_matches_shared(shared_dir: Path) -> None:
    for name in ("parameters.toml", "thrust_characteristics.csv"):
        assert PARAMETERS_FILE.with_name(name).read_bytes() == (shared_dir / "tras" / name).read_bytes()
    with open(shared_dir / "tras" / "thrust_characteristics.csv") as stream:
        rows = [r for r in csv.reader(line for line in stream if not line.startswith("#"))]
    assert len(rows) == 82  # header and 81 points


@pytest.mark.parametrize("fmu_name", ["plant_fmu", "controller_fmu"])
def test_another_fmus_guid_is_refused_at_instantiation(fmu_name: str, request: pytest.FixtureRequest) -> None:
    """The front compares fmuGUID with the FMU's own modelDescription: its value-reference table is that file's."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    path = str(request.getfixturevalue(fmu_name))
    md, folder = read_model_description(path), extract(path)
    logged = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, text: logged.append(text.decode()))
    fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=folder,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="wrong")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=callbacks)
    assert logged == [f"fmi2Instantiate: fmuGUID {{00000000-0000-0000-0000-000000000000}} is not this FMU's, {md.guid}"]


def test_in_initialisation_the_outputs_follow_the_start_values_set(plant: FmuInstance) -> None:
    """The InitialUnknowns are computed when read after a value was set, and only then."""
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.enterInitializationMode()
    assert plant.get(["psi"]) == [pytest.approx(-0.4910859, abs=1e-7)]
    plant.set({"psi_0": 0.25})
    assert plant.get(["psi", "psi"]) == [0.25, 0.25]
    plant.set({"u_main": 0.6})
    assert plant.get(["F_psi"])[0] == pytest.approx(VENDOR_TABLES.main.force_at(0.6))
