"""``tras-cosim bench``: the paper scenario's speed, side by side with a floor of two trivial FMUs.

The floor is two pythonfmu FMUs with exactly the interfaces of ours (same inputs, outputs and
connections) that do no work, run by the same master loop with the same recording. The ratio of the
full loop to the floor is what we track: it does not depend on how fast or loaded the machine is.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from pythonfmu import FmuBuilder

from .fmu_build import ENTRY_DIR, RECIPES
from .master import Cosimulation
from .paths import artifacts_dir
from .scenario import Scenario, load_scenario
from .system import Component, SystemDescription, load_system


def build_floor(fmu_dir: Path, work: Path) -> tuple[SystemDescription, Path]:
    """Trivial FMUs with the interfaces of the real ones, and the system that couples them."""
    from fmpy import read_model_description

    system = load_system()
    components = []
    for recipe, component in zip(RECIPES, sorted(system.components, key=lambda c: c.fmu != RECIPES[0].file_name),
                                 strict=True):
        md = read_model_description(str(fmu_dir / recipe.file_name))
        model_name = f"Floor{md.modelName}"
        stage = work / model_name
        stage.mkdir()
        script = stage / f"tras_bench_floor_{md.modelName.lower()}.py"
        shutil.copyfile(ENTRY_DIR / "bench_floor.py", script)
        interface = {"model_name": model_name,
                     "inputs": [v.name for v in md.modelVariables if v.causality == "input"],
                     "outputs": [v.name for v in md.modelVariables if v.causality == "output"]}
        (stage / "interface.json").write_text(json.dumps(interface))
        saved_path = list(sys.path)
        try:
            FmuBuilder.build_FMU(script, dest=work, project_files=[stage / "interface.json"])
        finally:
            sys.path[:] = saved_path
            sys.modules.pop(script.stem, None)
        components.append(Component(component.name, f"{model_name}.fmu"))
    order = {c.name: i for i, c in enumerate(system.components)}
    components.sort(key=lambda c: order[c.name])
    return replace(system, name=f"{system.name}Floor", components=tuple(components)), work


def _time_loops(loops: list[tuple[SystemDescription | None, Path, Scenario, Path]], repeat: int) -> list[float]:
    """Best stepping time (s) of each loop over ``repeat`` rounds, the loops interleaved in every round so
    that a change in the machine's load hits all of them alike; every step is recorded to CSV."""
    best = [float("inf")] * len(loops)
    for _ in range(repeat):
        for i, (system, fmu_dir, scenario, out) in enumerate(loops):
            with Cosimulation(system, fmu_dir) as cosim:
                best[i] = min(best[i], cosim.run(scenario, out, keep=False).stepping_seconds)
    return best


def run_benchmark(args: argparse.Namespace) -> int:
    """Print wall time, microseconds per macro step and real-time factor of both loops, and their ratio."""
    scenario = load_scenario("paper")
    fmu_dir = artifacts_dir()
    repeat = max(1, args.repeat)
    with tempfile.TemporaryDirectory(prefix="tras_bench_") as tmp:
        tmp = Path(tmp)
        floor_system, floor_dir = build_floor(fmu_dir, tmp)
        floor_scenario = replace(scenario, start_values={}, signals=())
        started = time.perf_counter()
        full, floor = _time_loops([(None, fmu_dir, scenario, tmp / "full"),
                                   (floor_system, floor_dir, floor_scenario, tmp / "floor")], repeat)
        wall = time.perf_counter() - started
    simulated = scenario.stop_time - scenario.start_time
    for label, seconds in (("full loop (TrasController + TrasPlant)", full), ("floor (two trivial FMUs)", floor)):
        print(f"{label}: {seconds:.2f} s of stepping for {scenario.steps} steps, "
              f"{seconds / scenario.steps * 1e6:.1f} us per macro step, "
              f"real-time factor {simulated / seconds:.1f}")
    ratio = full / floor
    print(f"full / floor ratio: {ratio:.2f} (target <= 4); real-time factor target >= 10: "
          f"{'met' if simulated / full >= 10 else 'NOT met'}; total wall time {wall:.1f} s")
    return 0
