"""The fmpy co-simulation master: fixed communication steps, Gauss-Seidel or Jacobi coupling.

Gauss-Seidel (the default) steps the components in the system's order and hands each one the outputs
that the components before it produced in this very step: the controller samples the encoders at t_k and
the plant then integrates over [t_k, t_k+1] with that fresh PWM, the paper's digital loop. Jacobi steps
every component on the outputs of the previous step, as libcosim and ECOS do, so the plant receives the
PWM computed at t_k-1: one sample (1 ms) of extra delay in the loop.

Every output of every component is recorded at every communication point into ``results.csv`` (FMI
cross-check layout: time first, quoted names), written as the run goes.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from .config_errors import ConfigError
from .fmu_instance import FMI2_WARNING, FmuCallError, FmuInstance, RealPort
from .paths import artifacts_dir
from .scenario import Scenario
from .scenario_check import check_scenario
from .system import SYSTEM_FILE, SystemDescription, load_system

FLUSH_EVERY = 1000
"""Rows buffered before they are written; a failure loses none of them (they are flushed first)."""


class CosimError(RuntimeError):
    """A co-simulation that stopped: one line naming the component, the time and the FMU's message."""


@dataclass
class RunResult:
    """What a run produced."""

    columns: list[str]
    data: np.ndarray | None
    csv_path: Path | None
    steps: int
    stepping_seconds: float

    def column(self, name: str) -> np.ndarray:
        """One recorded column by name (``time``, ``plant.phi``, ...)."""
        return self.data[:, self.columns.index(name)]


class _Node:
    """One component during a run: its FMU instance and preallocated ports."""

    def __init__(self, name: str, instance: FmuInstance) -> None:
        self.name = name
        self.instance = instance
        outputs = [v.name for v in instance.model_description.modelVariables if v.causality == "output"]
        self.outputs: RealPort = instance.real_port(outputs)
        self.inputs: RealPort | None = None
        self.feeds: list[tuple[int, RealPort, int]] = []
        self.signals: list[tuple[int, Any]] = []


class Cosimulation:
    """A system of FMUs, instantiated once; :meth:`run` may be called again after :meth:`reset`."""

    def __init__(self, system: SystemDescription | None = None, fmu_dir: Path | None = None,
                 logging_on: bool = True) -> None:
        self.system = load_system(SYSTEM_FILE) if system is None else system
        fmu_dir = artifacts_dir() if fmu_dir is None else Path(fmu_dir)
        self.nodes: list[_Node] = []
        try:
            for component in self.system.components:
                path = fmu_dir / component.fmu
                if not path.is_file():
                    raise CosimError(f"{component.name}: {path} does not exist (run 'tras-cosim build' first)")
                self.nodes.append(_Node(component.name, FmuInstance(path, component.name, logging_on)))
        except FmuCallError as error:
            self.close()
            raise CosimError(str(error)) from None
        except BaseException:
            self.close()
            raise
        self.by_name = {node.name: node for node in self.nodes}
        self.columns = ["time"] + [f"{n.name}.{v}" for n in self.nodes for v in n.outputs.names]
        self.row_format = ",".join(["%.17g"] * len(self.columns))
        self.message_marks = {node.name: 0 for node in self.nodes}
        self._wire()

    def _wire(self) -> None:
        for node in self.nodes:
            node.input_names = [c.target.variable for c in self.system.inputs_of(node.name)]
        for connection in self.system.connections:
            source = self.by_name[connection.source.component]
            target = self.by_name[connection.target.component]
            for end, node in ((connection.source, source), (connection.target, target)):
                if end.variable not in node.instance.variables:
                    raise ConfigError(f"connection {connection.source} -> {connection.target}: "
                                      f"{node.name} has no variable {end.variable!r}")
            if connection.source.variable not in source.outputs.names:
                raise ConfigError(f"connection {connection.source} -> {connection.target}: "
                                  f"{connection.source} is not an output")

    # --- setup ------------------------------------------------------------------------------------------
    def _prepare_ports(self, scenario: Scenario) -> None:
        """Input ports for connected inputs and the scenario's signals."""
        for node in self.nodes:
            names = list(node.input_names)
            for signal in scenario.signals:
                if signal.target.component == node.name:
                    if signal.target.variable in names:
                        raise ConfigError(f"scenario {scenario.name}: signal to {signal.target} "
                                          "targets an input that a connection already feeds")
                    names.append(signal.target.variable)
            for name in names:
                variable = node.instance.variable(name)
                if variable.causality != "input":
                    raise ConfigError(f"scenario {scenario.name}: {node.name}.{name} is not an input")
            node.inputs = node.instance.real_port(names) if names else None
            node.feeds = []
            node.signals = []
            for connection in self.system.inputs_of(node.name):
                source = self.by_name[connection.source.component]
                node.feeds.append((names.index(connection.target.variable), source.outputs,
                                   source.outputs.names.index(connection.source.variable)))
            for signal in scenario.signals:
                if signal.target.component == node.name:
                    node.signals.append((names.index(signal.target.variable), signal))

    def _check_start_values(self, scenario: Scenario) -> None:
        """Start values and signal targets against the FMUs' variables (:mod:`cosim.scenario_check`)."""
        check_scenario(scenario, {node.name: node.instance.variables for node in self.nodes})

    def initialize(self, scenario: Scenario) -> None:
        """setupExperiment, start values, initialisation with the initial outputs propagated."""
        self._check_start_values(scenario)
        self._prepare_ports(scenario)
        t0, stop = scenario.start_time, scenario.stop_time
        try:
            for node in self.nodes:
                node.instance.initialize(t0, stop, scenario.start_values.get(node.name, {}))
                for index, signal in node.signals:
                    node.instance.set({node.inputs.names[index]: signal.value_at(t0)})
            # Propagate the initial outputs along the connections until nothing changes.
            for _ in range(len(self.nodes) + 1):
                changed = False
                for connection in self.system.connections:
                    source = self.by_name[connection.source.component].instance
                    target = self.by_name[connection.target.component].instance
                    value = source.get([connection.source.variable])[0]
                    if target.get([connection.target.variable])[0] != value:
                        target.set({connection.target.variable: value})
                        changed = True
                if not changed:
                    break
            for node in self.nodes:
                node.instance.exit_initialization()
                self._check(node, node.outputs.read(), "getReal", t0)
                if node.inputs is not None:
                    self._check(node, node.inputs.read(), "getReal", t0)
        except FmuCallError as error:
            raise CosimError(str(error)) from None

    @staticmethod
    def _check(node: _Node, status: int, call: str, t: float) -> None:
        if status > FMI2_WARNING:  # the only test on the hot path; the message is FmuInstance's
            try:
                node.instance.check(status, call, t)
            except FmuCallError as error:
                raise CosimError(str(error)) from None

    # --- stepping ---------------------------------------------------------------------------------------
    def run(self, scenario: Scenario, out_dir: Path | None = None, progress: bool = False,
            keep: bool = True) -> RunResult:
        """Initialise and run ``scenario``; write ``results.csv`` into ``out_dir`` if given."""
        self.initialize(scenario)
        steps, h, t0 = scenario.steps, scenario.step_size, scenario.start_time
        data = np.empty((steps + 1, len(self.columns))) if keep else None
        csv_path = None
        stream = None
        if out_dir is not None:
            out_dir = Path(out_dir)
            out_dir.mkdir(parents=True, exist_ok=True)
            csv_path = out_dir / "results.csv"
            stream = open(csv_path, "w", newline="")
            stream.write(",".join(f'"{c}"' for c in self.columns) + "\n")
        buffer: list[str] = []
        nodes = self.nodes
        gauss_seidel = scenario.coupling == "gauss-seidel"
        bar = tqdm(total=steps, disable=not progress, unit="step", mininterval=0.5, desc=scenario.name)
        started = time.perf_counter()
        k = 0
        try:
            self._record(self._row(t0), 0, data, buffer)
            for k in range(steps):
                t = t0 + k * h
                if gauss_seidel:
                    for node in nodes:
                        self._feed(node, t)
                        self._check(node, node.instance.do_step(t, h), "doStep", t)
                        self._check(node, node.outputs.read(), "getReal", t + h)
                else:
                    for node in nodes:
                        self._feed(node, t)
                    for node in nodes:
                        self._check(node, node.instance.do_step(t, h), "doStep", t)
                    for node in nodes:
                        self._check(node, node.outputs.read(), "getReal", t + h)
                self._record(self._row(t0 + (k + 1) * h), k + 1, data, buffer)
                if len(buffer) >= FLUSH_EVERY:
                    self._flush(stream, buffer)
                    bar.update(FLUSH_EVERY)
            stepping = time.perf_counter() - started
        except CosimError:
            if data is not None:
                data = data[: k + 1]
            raise
        finally:
            self._flush(stream, buffer)
            if stream is not None:
                stream.close()
            bar.close()
            if out_dir is not None:
                self.write_messages(out_dir / "messages.log")
        return RunResult(self.columns, data, csv_path, steps, stepping)

    def _feed(self, node: _Node, t: float) -> None:
        port = node.inputs
        if port is None:
            return
        values = port.values
        for index, source, source_index in node.feeds:
            values[index] = source.values[source_index]
        for index, signal in node.signals:
            values[index] = signal.value_at(t)
        self._check(node, port.write(), "setReal", t)

    def _row(self, t: float) -> list[float]:
        row = [t]
        for node in self.nodes:
            row.extend(node.outputs.values)
        return row

    def _record(self, row: list[float], index: int, data: np.ndarray | None, buffer: list[str]) -> None:
        if data is not None:
            data[index] = row
        buffer.append(self.row_format % tuple(row))

    @staticmethod
    def _flush(stream: Any, buffer: list[str]) -> None:
        if stream is not None and buffer:
            stream.write("\n".join(buffer) + "\n")
            stream.flush()
        buffer.clear()

    # --- messages, reset, close -------------------------------------------------------------------------
    def new_messages(self) -> list[str]:
        """FMU messages of Warning or worse since the last call, each as 'component: [Status] text'."""
        found = []
        for node in self.nodes:
            mark = self.message_marks[node.name]
            found += [f"{node.name}: {m}" for m in node.instance.problems(mark)]
            self.message_marks[node.name] = len(node.instance.messages)
        return found

    def write_messages(self, path: Path) -> None:
        """Every message the FMUs logged, one per line."""
        lines = [f"{node.name}: {m}" for node in self.nodes for m in node.instance.messages]
        Path(path).write_text("".join(line + "\n" for line in lines))

    def reset(self) -> None:
        """fmi2Reset every component, ready for another :meth:`run`."""
        for node in self.nodes:
            try:
                node.instance.reset()
            except FmuCallError as error:
                raise CosimError(str(error)) from None
            node.instance.messages.clear()
        self.message_marks = {node.name: 0 for node in self.nodes}

    def close(self) -> None:
        """Free every FMU instance."""
        for node in self.nodes:
            node.instance.close()
        self.nodes = []

    def __enter__(self) -> Cosimulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_run_metadata(out_dir: Path, scenario: Scenario, result: RunResult, cosim: Cosimulation) -> None:
    """``run.json`` beside the results: scenario, coupling, FMU GUIDs and timing."""
    meta = {
        "scenario": scenario.name, "coupling": scenario.coupling, "step_size": scenario.step_size,
        "start_time": scenario.start_time, "stop_time": scenario.stop_time, "steps": result.steps,
        "stepping_seconds": result.stepping_seconds,
        "real_time_factor": (scenario.stop_time - scenario.start_time) / result.stepping_seconds
        if result.stepping_seconds > 0 else math.inf,
        "fmus": {n.name: {"file": n.instance.path.name, "guid": n.instance.model_description.guid}
                 for n in cosim.nodes},
        "start_values": scenario.start_values,
        "parameters": {n.name: n.instance.parameter_values() for n in cosim.nodes},
        "signals": [{"to": str(s.target), "times": s.times, "values": s.values} for s in scenario.signals],
    }
    (Path(out_dir) / "run.json").write_text(json.dumps(meta, indent=2) + "\n")


def run_scenario(scenario: Scenario, out_dir: Path | None = None, fmu_dir: Path | None = None,
                 progress: bool = False, keep: bool = True) -> RunResult:
    """Instantiate the system, run ``scenario`` once, and free the FMUs."""
    with Cosimulation(fmu_dir=fmu_dir) as cosim:
        result = cosim.run(scenario, out_dir, progress=progress, keep=keep)
        if out_dir is not None:
            write_run_metadata(out_dir, scenario, result, cosim)
        return result
