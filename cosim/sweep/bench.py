"""``tras-cosim bench --sweep``: campaign throughput with 1 and 2 local workers, measured side by side.

It runs the first ``RUNS`` runs of ``robust-200`` shortened to ``STOP_TIME`` (the full 60 s would make the
benchmark take several minutes), first in this process to compare reusing the FMU instances (fmi2Reset)
with instantiating them for every run, then on the local process pool with 1 and with 2 workers, in
``--repeat`` interleaved rounds keeping the best of each. Pool timings run from starting the pool to the
last row, so they include the workers' start-up, as a user's campaign does.
"""

from __future__ import annotations

import argparse
import resource
import time

from ..master import Cosimulation
from .campaign import load_campaign, with_runs
from .engines import LocalEngine, available_cores
from .fmus import FmuSet, load_fmus
from .runner import build_tasks
from .worker import RunTask, release, run_task

CAMPAIGN = "robust-200"
RUNS = 12
STOP_TIME = 20.0
"""s: the shortened scenario (the controller is active from 5 s, both axes move)."""
LIFECYCLE_COUNT = 20
IN_PROCESS_RUNS = 5
"""The first of them is untimed (it instantiates in either mode)."""
TARGET_EFFICIENCY = 0.85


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


def time_pool(tasks: list[RunTask], fmus: FmuSet, workers: int) -> float:
    """Wall seconds for all ``tasks`` on a fresh local pool of ``workers``, start-up included."""
    started = time.perf_counter()
    engine = LocalEngine(fmus, workers)
    try:
        futures = [engine.submit(task) for task in tasks]
        failed = [row for row in map(engine.result, engine.as_completed(futures)) if row["status"] != "ok"]
    finally:
        engine.close()
    if failed:
        raise RuntimeError(f"benchmark run {failed[0]['index']} failed: {failed[0]['reason']}")
    return time.perf_counter() - started


def run_sweep_benchmark(args: argparse.Namespace) -> int:
    """Print reuse against re-instantiation, runs per minute at 1 and 2 workers, and the efficiency."""
    fmus = load_fmus()
    campaign = with_runs(load_campaign(CAMPAIGN), RUNS, STOP_TIME)
    tasks = build_tasks(campaign, fmus)
    rounds = max(1, args.repeat)
    print(f"sweep benchmark: the first {RUNS} runs of {CAMPAIGN}, shortened to {STOP_TIME:g} s of the 60 s "
          f"scenario; {rounds} round(s), best kept; {available_cores()} cores")
    instantiate, reset = min(time_lifecycle(fmus) for _ in range(rounds))
    print(f"  FMU pair: instantiate + free {1000.0 * instantiate:.1f} ms, fmi2Reset {1000.0 * reset:.1f} ms")
    sample = tasks[:IN_PROCESS_RUNS]
    reuse, reuse_mem = min(time_in_process(sample, fmus, reuse=True) for _ in range(rounds))
    fresh, fresh_mem = min(time_in_process(sample, fmus, reuse=False) for _ in range(rounds))
    print(f"  one process, {len(sample) - 1} runs: reuse with fmi2Reset {reuse:.3f} s/run, re-instantiate "
          f"{fresh:.3f} s/run ({fresh - reuse:+.3f} s/run, {100.0 * (fresh / reuse - 1.0):+.1f} %); peak memory "
          f"growth {reuse_mem:.1f} MiB reusing, {fresh_mem:.1f} MiB re-instantiating")
    best = {1: float("inf"), 2: float("inf")}
    for _ in range(rounds):
        for workers in best:
            best[workers] = min(best[workers], time_pool(tasks, fmus, workers))
    rate = {workers: 60.0 * RUNS / seconds for workers, seconds in best.items()}
    efficiency = rate[2] / (2.0 * rate[1])
    for workers, seconds in best.items():
        print(f"  {workers} worker{'s' * (workers > 1)}: {RUNS} runs in {seconds:.1f} s = {rate[workers]:.1f} runs/min")
    verdict = "meets" if efficiency >= TARGET_EFFICIENCY else "misses"
    print(f"  scaling efficiency at 2 workers: {100.0 * efficiency:.1f} % ({verdict} the "
          f"{100.0 * TARGET_EFFICIENCY:.0f} % target)")
    return 0
