"""The benchmarks' parts on short runs: the floor has exactly our FMUs' interfaces, and every timer times real,
recorded runs (the benchmarks themselves take minutes: ``tras-cosim bench``)."""

from __future__ import annotations

import csv
import math
from dataclasses import replace
from pathlib import Path

import pytest
from fmpy import read_model_description

from cosim.bench.closed_loop import _time_loops, build_floor
from cosim.bench.sweep import time_in_process, time_lifecycle
from cosim.sweep.campaign import load_campaign, with_runs
from cosim.sweep.fmus import load_fmus
from cosim.sweep.runner import build_tasks
from cosim.system.description import load_system
from cosim.system.scenario import load_scenario


@pytest.fixture(scope="module")
def fmus(plant_fmu: Path, controller_fmu: Path) -> Path:
    return plant_fmu.parent


def interface(path: Path) -> tuple[list[str], list[str]]:
    variables = read_model_description(str(path)).modelVariables
    return ([v.name for v in variables if v.causality == "input"],
            [v.name for v in variables if v.causality == "output"])


def test_the_floor_has_our_interfaces_and_connections_and_both_loops_are_timed(fmus: Path, tmp_path: Path) -> None:
    ours = load_system()
    (tmp_path / "floor").mkdir()
    floor, floor_dir = build_floor(fmus, tmp_path / "floor")
    assert floor.connections == ours.connections
    assert [c.name for c in floor.components] == [c.name for c in ours.components]
    for mine, trivial in zip(ours.components, floor.components, strict=True):
        assert interface(floor_dir / trivial.fmu) == interface(fmus / mine.fmu)

    scenario = replace(load_scenario("paper"), stop_time=0.05)
    loops = [("full", None, fmus, scenario, tmp_path / "full"),
             ("floor", floor, floor_dir, replace(scenario, start_values={}, signals=()), tmp_path / "trivial")]
    times = _time_loops(loops, repeat=1, progress=False)
    assert len(times) == 2 and all(0.0 < t < math.inf for t in times)
    for _, _, _, _, out in loops:  # every step recorded, as in the benchmark
        with open(out / "results.csv") as stream:
            assert sum(1 for _ in csv.reader(stream)) == 1 + scenario.steps + 1


def test_the_sweep_benchmarks_timers_time_runs_that_succeed(fmus: Path) -> None:
    fmu_set = load_fmus(fmus)
    instantiate, reset = time_lifecycle(fmu_set, count=2)
    assert 0.0 < instantiate and 0.0 < reset
    tasks = build_tasks(with_runs(load_campaign("robust-200"), 3, 0.02), fmu_set)
    for reuse in (True, False):
        seconds, memory = time_in_process(tasks, fmu_set, reuse=reuse)
        assert 0.0 < seconds < math.inf and math.isfinite(memory)


@pytest.mark.parametrize("mode, missing", [([], "TrasPlant.fmu"), (["--sweep"], "TrasController.fmu"),
                                           (["--tools"], "TrasClosedLoop.ssp")])
def test_every_bench_mode_takes_its_fmus_from_fmu_dir(mode: list[str], missing: str, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture) -> None:
    """``--fmu-dir`` is where each benchmark reads its FMUs (or the SSP), never the artifacts behind the user's
    back: an empty folder is a one-line error naming the file it lacks."""
    from cosim.cli import main

    assert main(["bench", *mode, "--fmu-dir", str(tmp_path), "--repeat", "1"]) == 1
    error = capsys.readouterr().err.strip()
    assert error.startswith("tras-cosim: error:") and str(tmp_path / missing) in error and "\n" not in error
