"""``tras-cosim bench --sweep``: campaign throughput with 1 and 2 local workers, measured side by side.

First, in this process: instantiating and freeing the FMU pair against fmi2Reset, and runs of
``robust-200`` shortened to ``IN_PROCESS_STOP_TIME`` reusing the instances or instantiating them per run.
Then the first ``RUNS`` runs, shortened to ``STOP_TIME`` (the full 60 s would make the benchmark take
several minutes), on the local process pool with 1 and with 2 workers, in ``--repeat`` rounds. Each pool
is started and every worker warmed with one run first (that start-up, a few seconds once per campaign, is
printed beside the rate), so the rates are the steady throughput that decides how long a campaign of
hundreds of runs takes. The efficiency is the median over the rounds of rate(2) / (2 rate(1)), each
round timing both pools back to back in alternating order: this machine's speed drifts by some 25 % over
tens of seconds, so only measurements taken close together compare.
"""

from __future__ import annotations

import resource
import statistics
import time
from pathlib import Path

from ..run.master import Cosimulation
from ..sweep.campaign import load_campaign, with_runs
from ..sweep.engines import LocalEngine, available_cores
from ..sweep.fmus import FmuSet, load_fmus
from ..sweep.runner import build_tasks
from ..sweep.worker import RunTask, release, run_task
from .targets import against_target

CAMPAIGN = "robust-200"
RUNS = 12
STOP_TIME = 20.0
"""s: the shortened scenario (the controller is active from 5 s, both axes move)."""
LIFECYCLE_COUNT = 20
IN_PROCESS_RUNS = 11
"""The first of them is untimed (it instantiates in either mode)."""
IN_PROCESS_STOP_TIME = 6.0
"""s: short runs, so the fixed per-run cost of instantiating stands out of the machine's timing noise."""
TARGET_EFFICIENCY = 0.90


def _max_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def time_in_process(tasks: list[RunTask], fmus: FmuSet, reuse: bool) -> tuple[float, float]:
    """Mean seconds per run in this process over ``tasks[1:]`` after an untimed first run, and the growth
    of the process's peak memory (MiB) over them."""
    rss, started = 0.0, 0.0
    for k, task in enumerate(tasks):
        if k == 1:
            rss, started = _max_rss_mib(), time.perf_counter()
        row = run_task(task, fmus.folder, reuse=reuse)
        if row["status"] != "ok":
            raise RuntimeError(f"benchmark run {task.index} failed: {row['reason']}")
    seconds = (time.perf_counter() - started) / (len(tasks) - 1)
    release()
    return seconds, _max_rss_mib() - rss


def time_lifecycle(fmus: FmuSet, count: int = LIFECYCLE_COUNT) -> tuple[float, float]:
    """Mean seconds to instantiate and free the FMU pair, and to fmi2Reset it, in this process."""
    Cosimulation(fmu_dir=fmus.folder).close()  # untimed: first loads
    started = time.perf_counter()
    for _ in range(count):
        Cosimulation(fmu_dir=fmus.folder).close()
    instantiate = (time.perf_counter() - started) / count
    with Cosimulation(fmu_dir=fmus.folder) as cosim:
        started = time.perf_counter()
        for _ in range(count):
            cosim.reset()
        reset = (time.perf_counter() - started) / count
    return instantiate, reset


def _run_all(engine: LocalEngine, tasks: list[RunTask]) -> None:
    futures = [engine.submit(task) for task in tasks]
    failed = [row for row in map(engine.result, engine.as_completed(futures)) if row["status"] != "ok"]
    if failed:
        raise RuntimeError(f"benchmark run {failed[0]['index']} failed: {failed[0]['reason']}")


def time_pool(tasks: list[RunTask], fmus: FmuSet, workers: int) -> tuple[float, float]:
    """Seconds to start a local pool of ``workers`` and warm each with one run, then seconds for ``tasks``."""
    started = time.perf_counter()
    engine = LocalEngine(fmus, workers)
    try:
        _run_all(engine, tasks[:workers])
        warm = time.perf_counter()
        _run_all(engine, tasks)
        return warm - started, time.perf_counter() - warm
    finally:
        engine.close()


def run_sweep_benchmark(repeat: int = 3, fmu_dir: Path | None = None) -> int:
    """Print reuse against re-instantiation, runs per minute at 1 and 2 workers, and the efficiency, over
    ``repeat`` rounds, with the FMUs of ``fmu_dir`` (default: the artifacts')."""
    fmus = load_fmus(fmu_dir)
    campaign = with_runs(load_campaign(CAMPAIGN), RUNS, STOP_TIME)
    tasks = build_tasks(campaign, fmus)
    rounds = max(1, repeat)
    print(f"sweep benchmark: the first {RUNS} runs of {CAMPAIGN}, shortened to {STOP_TIME:g} s of the 60 s "
          f"scenario; {rounds} round(s); {available_cores()} cores", flush=True)
    instantiate, reset = min(time_lifecycle(fmus) for _ in range(rounds))
    print(f"  FMU pair: instantiate + free {1000.0 * instantiate:.1f} ms, fmi2Reset {1000.0 * reset:.1f} ms",
          flush=True)
    print(f"  one process: {IN_PROCESS_RUNS} runs of {IN_PROCESS_STOP_TIME:g} s reusing the FMUs, then "
          f"re-instantiating them, {rounds} round(s) each ...", flush=True)
    sample = build_tasks(with_runs(campaign, IN_PROCESS_RUNS, IN_PROCESS_STOP_TIME), fmus)
    reuse, reuse_mem = min(time_in_process(sample, fmus, reuse=True) for _ in range(rounds))
    fresh, fresh_mem = min(time_in_process(sample, fmus, reuse=False) for _ in range(rounds))
    print(f"  one process, {len(sample) - 1} runs of {IN_PROCESS_STOP_TIME:g} s: reuse with fmi2Reset "
          f"{reuse:.3f} s/run, re-instantiate {fresh:.3f} s/run ({fresh - reuse:+.3f} s/run, "
          f"{100.0 * (fresh / reuse - 1.0):+.1f} %); peak memory growth {reuse_mem:.1f} MiB reusing, "
          f"{fresh_mem:.1f} MiB re-instantiating", flush=True)
    startup, best, paired = {}, {1: float("inf"), 2: float("inf")}, []
    for round_ in range(rounds):
        measured = {}
        for workers in (1, 2) if round_ % 2 == 0 else (2, 1):  # alternate, so drift does not favour one
            startup[workers], measured[workers] = time_pool(tasks, fmus, workers)
            best[workers] = min(best[workers], measured[workers])
        paired.append(measured[1] / (2.0 * measured[2]))
        print(f"  round {round_ + 1}/{rounds}: {RUNS} runs in {measured[1]:.1f} s with 1 worker, "
              f"{measured[2]:.1f} s with 2 workers: efficiency {100.0 * paired[-1]:.1f} %", flush=True)
    for workers, seconds in best.items():
        print(f"  {workers} worker{'s' * (workers > 1)}: {RUNS} runs in {seconds:.1f} s = {60.0 * RUNS / seconds:.1f} "
              f"runs/min (best round; {startup[workers]:.1f} s to start the pool and warm each worker with one run)")
    efficiency = statistics.median(paired)
    figure = against_target(f"{100.0 * efficiency:.1f} %", f">= {100.0 * TARGET_EFFICIENCY:.0f} %")
    print(f"  scaling efficiency at 2 workers: {figure}, the median of the rounds' "
          + ", ".join(f"{100.0 * e:.1f} %" for e in paired) + f"; from the best rates {50.0 * best[1] / best[2]:.1f} %")
    return 0
