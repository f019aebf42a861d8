"""The output-error fit through the plant FMU: recovery, intervals, rotor gains from tachometers, non-convergence."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from reference_plant import reference_plant

from cosim.bench.identify import ROTOR_TRUTH, SENSORS, TRUTH
from cosim.cli import main
from cosim.identify.defaults import DEFAULT_PARAMETERS
from cosim.identify.excitation import SAFE, design
from cosim.identify.experiment import check_experiment, read_experiment, write_experiment
from cosim.identify.fit import identify
from cosim.identify.synthetic import record

NOISELESS = {"encoder_counts": 0}


def relative_errors(result, truth: dict[str, float]) -> dict[str, float]:
    return {p.name: abs(v / truth[p.name] - 1.0) for p, v in zip(result.parameters, result.values, strict=True)}


def covered(result, truth: dict[str, float]) -> list[bool]:
    return [bool(low <= truth[p.name] <= high) for p, (low, high) in zip(result.parameters, result.intervals,
                                                                         strict=True)]


@pytest.mark.slow
def test_without_noise_or_quantisation_the_fit_finds_the_truth(plant_fmu: Path) -> None:
    experiment, scale = record(plant_fmu, 24.0, 0.01, 3, {**TRUTH, **NOISELESS})
    assert scale == 1.0
    result = identify(experiment, plant_fmu, list(DEFAULT_PARAMETERS), workers=0)
    assert result.converged
    assert max(relative_errors(result, TRUTH).values()) < 1e-4
    assert max(result.rms().values()) < 1e-5  # rad: against an encoder count of 1.5e-3


@pytest.mark.slow
def test_with_quantised_encoders_alone_the_fit_recovers_within_a_tenth_of_a_percent(plant_fmu: Path) -> None:
    experiment, _ = record(plant_fmu, 24.0, 0.01, 3, {**TRUTH, "encoder_counts": 4096})
    result = identify(experiment, plant_fmu, list(DEFAULT_PARAMETERS), workers=0)
    assert result.converged and max(relative_errors(result, TRUTH).values()) < 1e-3
    quantum = 2 * np.pi / 4096
    assert all(rms == pytest.approx(quantum / np.sqrt(12), rel=0.15) for rms in result.rms().values())


@pytest.mark.slow
def test_with_quantised_noisy_encoders_the_fit_recovers_within_3_percent_and_covers(plant_fmu: Path) -> None:
    experiment, _ = record(plant_fmu, 30.0, 0.005, 4, {**TRUTH, **SENSORS, "noise_seed": 4})
    result = identify(experiment, plant_fmu, list(DEFAULT_PARAMETERS), workers=1)
    assert result.converged
    assert max(relative_errors(result, TRUTH).values()) < 0.03
    assert all(covered(result, TRUTH))
    # the residuals are the encoder noise and quantisation: 1 mrad and 1.53 mrad / sqrt(12)
    assert all(np.sqrt(1e-6 + (2 * np.pi / 4096) ** 2 / 12) == pytest.approx(rms, rel=0.1)
               for rms in result.rms().values())
    assert not result.poorly_excited() and not result.misfits()


@pytest.mark.slow
def test_the_intervals_cover_the_truth_over_seeds(plant_fmu: Path) -> None:
    """Five noise seeds, three parameters each: at 95 % coverage, 13 or fewer of 15 covered has a chance of 17 %,
    12 or fewer of 3 %; every truth must be covered at least 4 times of 5 and 13 of 15 overall."""
    hits = []
    for seed in range(5):
        experiment, _ = record(plant_fmu, 24.0, 0.01, 1, {**TRUTH, **SENSORS, "noise_seed": 100 + seed})
        hits.append(covered(identify(experiment, plant_fmu, list(DEFAULT_PARAMETERS), workers=1), TRUTH))
    hits = np.array(hits)
    assert hits.sum() >= 13 and hits.sum(axis=0).min() >= 4, hits


@pytest.mark.slow
def test_rotor_gains_off_by_20_percent_are_recovered_from_the_tachometers(plant_fmu: Path) -> None:
    truth = {**TRUTH, **ROTOR_TRUTH}
    experiment, _ = record(plant_fmu, 30.0, 0.01, 2, {**truth, **SENSORS, "noise_seed": 2, "rotor_model": 1})
    assert experiment.speeds == ("omega_main", "omega_tail")
    result = identify(experiment, plant_fmu, [*DEFAULT_PARAMETERS, *ROTOR_TRUTH], rotor_model=1)
    assert result.converged and result.signals[2:] == ["omega_main", "omega_tail"]
    errors = relative_errors(result, truth)
    assert max(errors[name] for name in ROTOR_TRUTH) < 0.05
    assert max(errors[name] for name in DEFAULT_PARAMETERS) < 0.03
    assert not result.misfits()


@pytest.mark.slow
def test_noisy_tachometers_in_the_start_values_stay_out_of_the_fits_model(plant_fmu: Path) -> None:
    """Start values taken from a scenario with noisy sensors (robust-rig's 20 rpm): the fit's model has ideal
    tachometers, so the speeds' residuals are the recording's noise alone, not that and the model's own."""
    sensors = {**SENSORS, "tacho_noise": 20.0, "rotor_model": 1}
    experiment, _ = record(plant_fmu, 24.0, 0.01, 2, {**TRUTH, **sensors, "noise_seed": 2})
    result = identify(experiment, plant_fmu, list(DEFAULT_PARAMETERS), rotor_model=1, start_values=sensors,
                      workers=0)
    assert result.start_values["tacho_noise"] == 0.0
    rms = result.rms()
    assert rms["omega_main"] == pytest.approx(20.0, rel=0.1) and rms["omega_tail"] == pytest.approx(20.0, rel=0.1)
    assert not result.misfits()  # the tachometers' noise is the recording's own: the model fits


@pytest.mark.slow
def test_a_rig_unlike_the_start_values_is_named_a_misfit(plant_fmu: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture) -> None:
    """A recording of a main rotor 15 % weaker than the start values say: the fitted dampings cannot make up for
    it, the pitch is left far beyond its noise, and the command line and the report say so, with what to do."""
    experiment, _ = record(plant_fmu, 24.0, 0.01, 3, {**TRUTH, **SENSORS, "noise_seed": 4, "thrust_scale_main": 0.85})
    result = identify(experiment, plant_fmu, list(DEFAULT_PARAMETERS), workers=0)
    assert [misfit.split(":")[0] for misfit in result.misfits()][-1] == "psi_m"
    rms, noise = result.rms()["psi_m"], result.noise_levels["psi_m"]
    assert rms > 5 * noise and noise == pytest.approx(np.sqrt(1e-6 + (2 * np.pi / 4096) ** 2 / 12), rel=0.2)
    path = tmp_path / "experiment.csv"
    write_experiment(path, experiment)
    assert main(["identify", str(path), "--out", str(tmp_path / "fit"), "--workers", "0",
                 "--fmu-dir", str(plant_fmu.parent)]) == 0
    printed = capsys.readouterr().out
    assert "the model does not fit psi_m: RMS" in printed and "--start-values" in printed
    assert "**the model does not fit** psi_m" in (tmp_path / "fit" / "report.md").read_text()


def test_the_excitation_keeps_to_its_safe_ranges_and_starts_and_ends_at_rest() -> None:
    for seed in range(20):
        time, u = design(60.0, 0.001, seed)
        assert SAFE["u_main"].low <= u[:, 0].min() and u[:, 0].max() <= SAFE["u_main"].high
        assert SAFE["u_tail"].low <= u[:, 1].min() and u[:, 1].max() <= SAFE["u_tail"].high
        rest = (time < 3.0) | (time >= 57.0)
        assert not u[rest].any() and u[~rest, 0].min() > 0.15 and np.abs(u[:, 1]).max() > 0.1


def test_experiment_ident_writes_the_profile_and_the_plant_response(tmp_path: Path, plant_fmu: Path,
                                                                    capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "exp"
    assert main(["experiment", "ident", "--out", str(out), "--duration", "20", "--sample-period", "0.01",
                 "--seed", "5", "--fmu-dir", str(plant_fmu.parent)]) == 0
    assert "safe ranges kept: u_main [0, 0.45]" in capsys.readouterr().out
    excitation = np.loadtxt(out / "excitation.csv", delimiter=",", skiprows=1)
    assert (out / "excitation.csv").read_text().splitlines()[0] == '"time","u_main","u_tail"'
    experiment = read_experiment(out / "experiment.csv")
    time, u = design(20.0, 0.01, 5)
    assert np.array_equal(excitation, np.column_stack([time, u])) and np.array_equal(experiment.u, u)
    quantum = 2 * np.pi / 4096  # the plant's default encoders
    assert np.allclose(experiment.columns["phi_m"] / quantum, np.round(experiment.columns["phi_m"] / quantum))
    assert SAFE["psi"].low <= experiment.columns["psi_m"].min() and experiment.columns["psi_m"].max() < 0.5


def test_experiment_ident_seeds_tachometer_noise_alone_with_its_seed(tmp_path: Path, plant_fmu: Path,
                                                                     capsys: pytest.CaptureFixture) -> None:
    """Start values with noisy tachometers, ideal encoders and no noise_seed: --seed is the noise's seed, as for
    noisy encoders (the same recording as with noise_seed given as that seed)."""
    speeds = []
    for extra in ("", "noise_seed = 5\n"):
        start_values = tmp_path / f"noisy{len(speeds)}.toml"
        start_values.write_text("[start_values.plant]\nrotor_model = 1\ntacho_noise = 20.0\n" + extra)
        out = tmp_path / f"exp{len(speeds)}"
        assert main(["experiment", "ident", "--out", str(out), "--duration", "16", "--sample-period", "0.01",
                     "--seed", "5", "--start-values", str(start_values), "--fmu-dir", str(plant_fmu.parent)]) == 0
        speeds.append(read_experiment(out / "experiment.csv").columns["omega_tail"])
    capsys.readouterr()
    assert np.array_equal(speeds[0], speeds[1])


def test_a_fit_that_does_not_converge_says_so_and_writes_its_best_estimate_marked(
        tmp_path: Path, plant_fmu: Path, capsys: pytest.CaptureFixture) -> None:
    experiment_dir, fit_dir = tmp_path / "exp", tmp_path / "fit"
    truth = tmp_path / "truth.toml"
    truth.write_text("[start_values.plant]\n" + "".join(f"{k} = {v!r}\n" for k, v in TRUTH.items()))
    assert main(["experiment", "ident", "--out", str(experiment_dir), "--duration", "20", "--sample-period", "0.01",
                 "--start-values", str(truth), "--fmu-dir", str(plant_fmu.parent)]) == 0
    capsys.readouterr()
    assert main(["identify", str(experiment_dir / "experiment.csv"), "--out", str(fit_dir), "--max-evaluations", "2",
                 "--workers", "0", "--fmu-dir", str(plant_fmu.parent)]) == 1
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "the fit did not converge" in error and "marked NOT CONVERGED" in error
    identified = (fit_dir / "identified.toml").read_text()
    assert identified.startswith("# NOT CONVERGED: ")
    assert "**NOT CONVERGED**" in (fit_dir / "report.md").read_text()
    assert (fit_dir / "fit_signals.png").is_file() and (fit_dir / "fit_residuals.png").is_file()


@pytest.mark.slow
def test_an_experiment_from_an_independent_integration_is_fitted_as_well(plant_fmu: Path) -> None:
    """The recording comes from the tests' own integration of eqs. (8)-(14) (DOP853, no code shared with the
    plant), with the encoders' noise and quantisation added here: the fit through the FMU finds its parameters."""
    period, duration = 0.01, 24.0
    time, u = design(duration, period, 8)
    states = reference_plant(lambda t: u[round(t / period), 0], lambda t: u[round(t / period), 1], period,
                             duration, changes=TRUTH)
    rng = np.random.default_rng(8)
    quantum = 2 * np.pi / 4096
    measured = {name: quantum * np.round((states[:, column] + rng.normal(0.0, 1e-3, len(time))) / quantum)
                for name, column in (("phi_m", 0), ("psi_m", 2))}
    experiment = check_experiment({"time": time, "u_main": u[:, 0], "u_tail": u[:, 1], **measured}, "independent")
    result = identify(experiment, plant_fmu, list(DEFAULT_PARAMETERS), workers=0)
    assert result.converged
    assert max(relative_errors(result, TRUTH).values()) < 0.03
    errors = np.array([value - TRUTH[name] for name, value in zip(result.names, result.values, strict=True)])
    assert np.all(np.abs(errors) < 4.0 * result.standard_errors)  # the coverage itself: over seeds, above


@pytest.mark.slow
def test_a_parameter_the_experiment_cannot_see_gets_an_infinite_interval_and_is_named(plant_fmu: Path) -> None:
    experiment, _ = record(plant_fmu, 20.0, 0.01, 3, {"c_phi": TRUTH["c_phi"], **NOISELESS})
    result = identify(experiment, plant_fmu, ["c_phi", "K_main"], workers=0)  # rotor_model = 0: no rotor speeds
    assert result.standard_errors[1] == np.inf and np.isfinite(result.standard_errors[0])
    assert result.values[1] == 6100.0 and abs(result.values[0] / TRUTH["c_phi"] - 1) < 1e-4
    assert any(text.startswith("K_main: the 95 % interval") for text in result.poorly_excited())


@pytest.mark.slow
def test_a_start_that_is_not_at_rest_is_fitted_by_naming_the_initial_state(plant_fmu: Path) -> None:
    truth = {**TRUTH, "phi_0": 0.05, "dphi_0": -0.1}
    experiment, _ = record(plant_fmu, 24.0, 0.01, 3, {**truth, **SENSORS, "noise_seed": 3})
    result = identify(experiment, plant_fmu, [*DEFAULT_PARAMETERS, "phi_0", "dphi_0"], workers=0)
    assert result.converged
    errors = relative_errors(result, truth)
    assert max(errors.values()) < 0.01


def test_an_excitation_that_would_leave_the_safe_ranges_is_refused_and_nothing_written(
        tmp_path: Path, plant_fmu: Path, capsys: pytest.CaptureFixture) -> None:
    loose = tmp_path / "loose.toml"
    loose.write_text("[start_values.plant]\nthrust_scale_tail = 30.0\n")  # a tail rotor 30 times stronger
    out = tmp_path / "exp"
    assert main(["experiment", "ident", "--out", str(out), "--duration", "20", "--sample-period", "0.01",
                 "--start-values", str(loose), "--fmu-dir", str(plant_fmu.parent)]) == 1
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "the excitation leaves the safe ranges" in error and "phi reaches" in error
    assert not out.exists()
