"""Campaign files, sampling from (seed, index), scenario files written back, the results table, resume
identity and divergence: everything of ``tras-cosim sweep`` that needs no co-simulation run."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.common.errors import ConfigError
from cosim.sweep.campaign import load_campaign, parse_campaign, with_runs
from cosim.sweep.engines import EngineChoice
from cosim.sweep.errors import SweepError
from cosim.sweep.fmus import FmuSet, load_fmus
from cosim.sweep.resume import check_manifest, first_difference
from cosim.sweep.sampling import nominal_values, run_rng, sample_run
from cosim.sweep.table import ResultsTable, format_cell, parse_cell, read_rows
from cosim.sweep.worker import divergence
from cosim.system.scenario import parse_scenario
from cosim.system.scenario_writer import scenario_toml

DATA = Path(__file__).resolve().parents[1] / "data"
TINY = DATA / "sweep-tiny.toml"


@pytest.fixture(scope="module")
def fmus(plant_fmu: Path, controller_fmu: Path) -> FmuSet:
    return load_fmus(plant_fmu.parent)


def tiny_data() -> dict:
    return tomllib.loads(TINY.read_text())


def parse(data: dict):
    return parse_campaign(data, "c.toml", "c", DATA)


# --- malformed campaigns: one line naming the key ---------------------------------------------------------
BAD = [
    ({"colour": "red"}, "unknown key 'colour'"),
    ({"runs": None}, "missing key 'runs'"),
    ({"runs": 0}, "key 'runs' must be an integer >= 1"),
    ({"runs": 10**8}, "key 'runs' = 100000000 exceeds the limit of 100000 (MAX_RUNS)"),  # it hung, preparing
    ({"name": "../../../x"}, "key 'name' must be 1 to 100 letters, digits, '_', '.' or '-'"),  # it escaped
    ({"name": "/abs/dir"}, "key 'name' must be 1 to 100 letters, digits, '_', '.' or '-'"),
    ({"seed": -1}, "key 'seed' must be an integer >= 0"),
    ({"seed": 1.5}, "key 'seed' must be an integer >= 0"),
    ({"scenario": "no-such-scenario"}, "key 'scenario'"),
    ({"stop_time": 10.0005}, "key 'stop_time' must be start_time plus a whole number of step_size"),
    ({"max_abs_angle": -1.0}, "key 'max_abs_angle' must be positive"),
    ({"parameters": {"plant": {"m_m": {"uniform": [0.5, 0.1]}}}}, "key 'parameters.plant.m_m.uniform'"),
    ({"parameters": {"plant": {"m_m": {"normal": [0.0, -0.1]}}}}, "key 'parameters.plant.m_m.normal'"),
    ({"parameters": {"plant": {"m_m": {"uniform": [0, 1], "normal": [0, 1]}}}}, "key 'parameters.plant.m_m'"),
    ({"parameters": {"plant": {"m_m": {"uniform": [0, "a"]}}}}, "key 'parameters.plant.m_m.uniform'"),
    ({"parameters": {"plant": {"m_m": {"uniform": [0, 1], "spread": 2}}}}, "key 'parameters.plant.m_m.spread'"),
    ({"parameters": {"plant": {"m_m": "heavy"}}}, "key 'parameters.plant.m_m' must be a finite number"),
    ({"noise": {"level": 0.001}}, "key 'noise' needs exactly the key 'std'"),
    ({"noise": {"std": {"uniform": [0, 1], "relative": True}}}, "unknown key 'noise.std.relative'"),
    ({"disturbances": [{"to": "plant.tau_dist_phi", "time": 1.0}]}, "key 'disturbances[0]'"),
    ({"disturbances": [{"to": "tau", "time": 1.0, "amplitude": 0.1}]}, "key 'disturbances[0].to'"),
]


@pytest.mark.parametrize(("change", "expected"), BAD, ids=[e for _, e in BAD])
def test_a_malformed_campaign_names_the_key(change: dict, expected: str) -> None:
    data = tiny_data() | change
    data = {k: v for k, v in data.items() if v is not None}
    with pytest.raises(ConfigError) as error:
        parse(data)
    assert expected in str(error.value)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize(("change", "expected"), [
    ({"parameters": {"plant": {"m_x": 1.0}}}, "key 'parameters.plant.m_x': plant has no parameter 'm_x'"),
    ({"parameters": {"rotor": {"m_m": 1.0}}}, "key 'parameters.rotor.m_m'"),
    ({"parameters": {"plant": {"encoder_counts": {"uniform": [1000, 4096]}}}},
     "key 'parameters.plant.encoder_counts': Integer parameters can only be fixed"),
    ({"parameters": {"plant": {"encoder_counts": 40.5}}},
     "key 'parameters.plant.encoder_counts': 40.5 (a float) is not an Integer in [0, 2147483647]"),
    ({"disturbances": [{"to": "plant.u_main", "time": 1.0, "amplitude": 0.1}]},
     "key 'disturbances[0].to': plant.u_main is not an unconnected input"),
    ({"disturbances": [{"to": "plant.phi", "time": 1.0, "amplitude": 0.1}]}, "key 'disturbances[0].to'"),
])
def test_a_campaign_the_fmus_cannot_honour_names_the_key(fmus: FmuSet, change: dict, expected: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(expected)):
        fmus.check(parse(tiny_data() | change))


def test_the_cli_reports_a_malformed_campaign_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.read_text().replace("runs = 6", "runs = 'six'").replace(
        'scenario = "sweep-tiny-scenario.toml"', f'scenario = "{DATA / "sweep-tiny-scenario.toml"}"'))
    assert main(["sweep", str(bad), "--out", str(tmp_path / "out"), "-q"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.toml: key 'runs' must be an integer >= 1" in err
    assert not (tmp_path / "out").exists()


def test_a_campaign_file_that_is_not_utf8_is_a_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_bytes(TINY.read_bytes().replace(b"Tests:", b"Tests \xff:"))
    assert main(["sweep", str(bad), "--out", str(tmp_path / "out"), "-q"]) == 1
    assert capsys.readouterr().err.startswith("tras-cosim: error: bad.toml: not valid UTF-8: byte 0xff at offset ")
    assert not (tmp_path / "out").exists()


def test_builtin_campaigns_load_by_name() -> None:
    campaign = load_campaign("robust-200")
    assert campaign.runs == 200 and campaign.scenario.name == "robust"
    assert 0.85 <= campaign.parameters[-1].quantity.a <= campaign.parameters[-1].quantity.b <= 1.0
    with pytest.raises(ConfigError, match="no such file or built-in campaign .*robust-200"):
        load_campaign("robust-2000")


# --- sampling ----------------------------------------------------------------------------------------------
def test_every_run_follows_from_seed_and_index_alone(fmus: FmuSet) -> None:
    campaign = load_campaign(TINY)
    nominals = nominal_values(campaign, fmus.default)
    runs = [sample_run(campaign, i, nominals) for i in range(campaign.runs)]
    again = [sample_run(campaign, i, nominals) for i in reversed(range(campaign.runs))][::-1]
    assert runs == again
    bigger = with_runs(campaign, 500)
    assert sample_run(bigger, 3, nominals) == runs[3]
    assert sample_run(bigger, 499, nominals).values != runs[3].values
    other_seed = replace(campaign, seed=campaign.seed + 1)
    assert all(sample_run(other_seed, i, nominals).values != runs[i].values for i in range(campaign.runs))
    assert len({r.values["plant.noise_seed"] for r in runs}) == campaign.runs


def test_draws_are_what_the_campaign_says(fmus: FmuSet) -> None:
    campaign = with_runs(load_campaign(TINY), 400)
    nominals = nominal_values(campaign, fmus.default)
    assert nominals == {"plant.c_psi": fmus.default(campaign.parameters[1].target)}  # the base sets no c_psi
    values = [sample_run(campaign, i, nominals).values for i in range(campaign.runs)]
    m_m = np.array([v["plant.m_m"] for v in values])
    assert m_m.min() >= -0.1 and m_m.max() <= 0.45 and np.ptp(m_m) > 0.5  # absolute uniform
    relative = np.array([v["plant.c_psi"] for v in values]) / nominals["plant.c_psi"] - 1.0
    assert abs(relative.mean()) < 0.02 and 0.08 < relative.std() < 0.12  # relative normal, std 0.1
    assert all(v["plant.noise_std_phi"] == v["plant.noise_std_psi"] for v in values)
    first = run_rng(campaign.seed, 0)
    assert values[0]["plant.m_m"] == first.uniform(-0.1, 0.45)  # the documented generator, in column order


def test_a_run_scenario_carries_its_draws_and_round_trips_through_its_file(fmus: FmuSet) -> None:
    campaign = load_campaign(TINY)
    spec = sample_run(campaign, 1, nominal_values(campaign, fmus.default))
    plant = spec.scenario.start_values["plant"]
    assert plant["m_m"] == spec.values["plant.m_m"] and plant["encoder_counts"] == 4096
    assert spec.scenario.start_values["controller"] == {"psi_move1_duration": 2.0, "phi_move1_start": 20.0}
    (signal,) = spec.scenario.signals
    assert str(signal.target) == "plant.tau_dist_phi"
    assert signal.times == (0.0, spec.values["plant.tau_dist_phi.time"])
    assert signal.values == (0.0, spec.values["plant.tau_dist_phi.amplitude"])
    text = scenario_toml(spec.scenario, "a header\nof two lines")
    assert text.startswith("# a header\n# of two lines\n")
    assert parse_scenario(tomllib.loads(text), "run", "run") == spec.scenario


# --- table, resume identity, divergence ---------------------------------------------------------------------
def test_the_table_drops_a_torn_last_row_and_keeps_exact_floats(tmp_path: Path) -> None:
    path = tmp_path / "results.csv"
    columns = ["index", "status", "reason", "x", "ok"]
    with ResultsTable(path, columns) as table:
        table.append({"index": 0, "status": "ok", "reason": "", "x": 0.1 + 0.2, "ok": True})
        table.append({"index": 1, "status": "failed", "reason": "a, b", "x": float("nan"), "ok": False})
    with open(path, "a") as stream:
        stream.write("2,ok,,0.12")  # a crash in the middle of a row
    with ResultsTable(path, columns) as table:
        assert table.finished() == {0, 1}
        table.append({"index": 2, "status": "ok", "reason": "", "x": 1e-300, "ok": True})
    header, rows = read_rows(path)
    assert header == columns and [r["index"] for r in rows] == ["0", "1", "2"]
    assert parse_cell(rows[0]["x"]) == 0.1 + 0.2 and rows[1]["reason"] == "a, b" and rows[0]["ok"] == "true"
    assert np.isnan(parse_cell(rows[1]["x"])) and parse_cell(rows[2]["x"]) == 1e-300
    assert format_cell(None) == "" and format_cell(np.float64(0.5)) == "0.5"


def test_resume_refuses_a_changed_campaign_naming_the_key(tmp_path: Path) -> None:
    campaign = load_campaign(TINY)
    check_manifest(tmp_path, campaign, "digest")
    check_manifest(tmp_path, with_runs(campaign, 60), "digest")  # more runs extend the campaign
    with pytest.raises(ConfigError, match="key 'seed' differs"):
        check_manifest(tmp_path, replace(campaign, identity={**campaign.identity, "seed": 24}), "digest")
    changed = with_runs(campaign, campaign.runs, stop_time=11.0)
    with pytest.raises(ConfigError, match="key 'scenario.stop_time' differs"):
        check_manifest(tmp_path, changed, "digest")
    with pytest.raises(SweepError, match="other FMUs"):
        check_manifest(tmp_path, campaign, "another digest")
    assert first_difference({"a": [1, {"b": 2}]}, {"a": [1, {"b": 3}]}) == "a[1].b"


def test_divergence_names_the_first_bad_value() -> None:
    columns = ["time", "plant.phi", "plant.psi"]
    data = np.array([[0.0, 0.0, -0.5], [0.1, 0.2, 0.1], [0.2, 4.0, 0.1], [0.3, np.inf, 0.1]])
    assert divergence(columns, data[:2], np.pi) == ""
    assert divergence(columns, data[:3], np.pi) == ("diverged: |plant.phi| = 4 rad exceeds max_abs_angle = "
                                                    "3.142 rad at t = 0.2 s")
    assert divergence(columns, data, np.pi) == "diverged: plant.phi is inf at t = 0.3 s"


def test_without_dask_a_dask_engine_is_one_clear_line(fmus: FmuSet, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now raises ImportError
    with pytest.raises(SweepError, match=r"^the Dask engines need dask\[distributed\]: pip install "
                                         r"'tras-cosim\[cluster\]'$"):
        EngineChoice(dask_local=2).start(fmus)
    with pytest.raises(SweepError, match="--workers must be at least 1, got 0"):
        EngineChoice(workers=0)


@pytest.mark.slow
def test_the_local_engine_does_not_import_dask() -> None:
    code = ("import sys, cosim.cli, cosim.sweep.runner, cosim.sweep.report, cosim.bench.sweep; "
            "sys.exit(any(m.split('.')[0] in ('dask', 'distributed') for m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
