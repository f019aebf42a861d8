"""``tras-cosim bench``: the paper scenario's speed, side by side with a floor of two trivial FMUs.

The floor is two pythonfmu FMUs with exactly the interfaces of ours (same inputs, outputs and
connections) that do no work, run by the same master loop with the same recording. The ratio of the
full loop to the floor is what we track first: it depends much less on how fast or loaded the machine is
than the real-time factor, printed after it.

``bench --tools`` runs ``TrasClosedLoop.ssp`` for its 60 s in libcosim and ECOS (through
:mod:`cosim.tools.libcosim_ecos`) and, in the same invocation, in this project's master with the same FMUs, start
values and Jacobi coupling, and prints the microseconds per step of each whole run.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from pythonfmu import FmuBuilder

from ..build.fmu_builder import ENTRY_DIR
from ..build.fmu_recipes import RECIPES
from ..common.paths import artifacts_dir
from ..run.master import Cosimulation
from ..system.description import Component, SystemDescription, load_system
from ..system.scenario import Scenario, load_scenario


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


TARGET_RATIO = 2.0
"""Full loop / floor, at most."""
TARGET_REAL_TIME_FACTOR = 25.0
"""Simulated seconds per second of stepping, at least (40 us per 1 ms step)."""
TARGET_RIG_RATIO = 1.2
"""The rig scenario (the rotors' dynamics in the plant, speed loops in the controller) against the paper's, at most."""
TARGET_PEER_SPEEDUP = 2.0
"""How many times faster than libcosim and ECOS the master must be."""


def _say(text: str) -> None:
    print(text, flush=True)


def _time_loops(loops: list[tuple[str, SystemDescription | None, Path, Scenario, Path]], repeat: int,
                progress: bool = True) -> list[float]:
    """Best stepping time (s) of each loop over ``repeat`` rounds, the loops interleaved in every round so
    that a change in the machine's load hits all of them alike; every step is recorded to CSV. With
    ``progress``, each round's times are printed as they come."""
    best = [float("inf")] * len(loops)
    for round_ in range(repeat):
        measured = []
        for i, (label, system, fmu_dir, scenario, out) in enumerate(loops):
            with Cosimulation(system, fmu_dir) as cosim:
                seconds = cosim.run(scenario, out, keep=False).stepping_seconds
            best[i] = min(best[i], seconds)
            measured.append(f"{label} {seconds / scenario.steps * 1e6:.1f} us/step")
        if progress:
            _say(f"  round {round_ + 1}/{repeat}: " + ", ".join(measured))
    return best


def run_benchmark(repeat: int = 3, progress: bool = True) -> int:
    """Print the full loop's ratio to the floor, then microseconds per step and real-time factors; ``repeat``
    interleaved rounds of each loop, the best kept."""
    scenario, rig = load_scenario("paper"), load_scenario("paper-rig")
    fmu_dir = artifacts_dir()
    repeat = max(1, repeat)
    simulated = scenario.stop_time - scenario.start_time
    _say(f"bench: the {simulated:g} s paper scenario ({scenario.steps} steps, every output recorded to CSV), "
         f"the floor and paper-rig, {repeat} interleaved round(s) of each, the best kept")
    with tempfile.TemporaryDirectory(prefix="tras_bench_") as tmp:
        tmp = Path(tmp)
        if progress:
            _say("  building the floor: two trivial FMUs with the interfaces of ours")
        floor_system, floor_dir = build_floor(fmu_dir, tmp)
        floor_scenario = replace(scenario, start_values={}, signals=())
        started = time.perf_counter()
        full, floor, rig_full = _time_loops([("full", None, fmu_dir, scenario, tmp / "full"),
                                             ("floor", floor_system, floor_dir, floor_scenario, tmp / "floor"),
                                             ("paper-rig", None, fmu_dir, rig, tmp / "rig")], repeat,
                                            progress=progress)
        wall = time.perf_counter() - started
    ratio = full / floor
    verdict = "met" if ratio <= TARGET_RATIO else "NOT met"
    _say(f"full / floor ratio: {ratio:.2f} (target <= {TARGET_RATIO:g}: {verdict})")
    for label, seconds in (("full loop (TrasController + TrasPlant)", full), ("floor (two trivial FMUs)", floor)):
        _say(f"{label}: {seconds / scenario.steps * 1e6:.1f} us per step, real-time factor "
             f"{simulated / seconds:.1f} ({seconds:.2f} s of stepping)")
    rig_ratio = rig_full / full
    _say(f"paper-rig / paper ratio: {rig_ratio:.2f} (target <= {TARGET_RIG_RATIO:g}: "
         f"{'met' if rig_ratio <= TARGET_RIG_RATIO else 'NOT met'}), {rig_full / rig.steps * 1e6:.1f} us per step")
    met = simulated / full >= TARGET_REAL_TIME_FACTOR
    _say(f"real-time factor target >= {TARGET_REAL_TIME_FACTOR:g}: {'met' if met else 'NOT met'}; "
         f"total wall time {wall:.1f} s")
    return 0


def run_tools_benchmark(ssp: Path | None = None) -> int:
    """The SSP's whole run in the master, libcosim and ECOS: microseconds per step of the stepping (values
    read as each tool reads them) and of the whole run (loading and initialising too). 0 if every tool
    ran or is missing here, 1 if one failed."""
    from ..build.ssp import SSP_NAME, read_experiment
    from ..tools.libcosim_ecos import ToolError, run_ecos, run_libcosim, run_master_jacobi, unavailable

    ssp = artifacts_dir() / SSP_NAME if ssp is None else Path(ssp)
    steps = read_experiment(ssp).steps()
    _say(f"bench --tools: {ssp.name} for its {steps} steps in each tool, Jacobi coupling")
    runs = (("fmpy master", None, run_master_jacobi), ("libcosim", "libcosim", run_libcosim),
            ("ECOS", "ecos", run_ecos))
    per_step: dict[str, float] = {}
    status = 0
    for label, tool, runner in runs:
        reason = None if tool is None else unavailable(tool)
        if reason is not None:
            _say(f"  {label}: cannot run here: {reason}")
            continue
        started = time.perf_counter()
        try:
            run = runner(ssp)
        except ToolError as error:
            _say(f"  {label}: failed: {error}")
            status = 1
            continue
        whole = time.perf_counter() - started
        per_step[label] = run.stepping_seconds / steps * 1e6
        _say(f"  {label}: {per_step[label]:.1f} us per step stepping, {whole / steps * 1e6:.1f} us per step "
             f"for the whole run of {whole:.1f} s")
    master = per_step.get("fmpy master")
    peers = {label: us for label, us in per_step.items() if label != "fmpy master"}
    if master is not None and peers:
        verdict = "met" if min(us / master for us in peers.values()) >= TARGET_PEER_SPEEDUP else "NOT met"
        _say("master speed-up in stepping: " + ", ".join(f"{us / master:.1f}x against {label}"
                                                          for label, us in peers.items())
             + f" (target >= {TARGET_PEER_SPEEDUP:g}x: {verdict})")
    return status
