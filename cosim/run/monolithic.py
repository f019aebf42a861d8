"""The closed loop without FMI: the plant and controller cores stepped in one plain Python loop.

It reproduces the master's Gauss-Seidel coupling step by step (controller sample at t_k with the plant's
encoder and tachometer readings, then the plant over [t_k, t_k+1] with the fresh PWM), from the same start values, so a
test can show that the FMI wrapping changes nothing.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from ..system.scenario import Scenario
from .cores import Cores, installed_cores


def config_from_start_values(slave_class: type, start_values: dict[str, Any]) -> Any:
    """The core configuration an FMU builds from its declared start values and these overrides."""
    values = {v.name: v.start for v in slave_class.VARIABLES}
    unknown = set(start_values) - set(values)
    if unknown:
        raise KeyError(f"{slave_class.__name__} has no variable {sorted(unknown)[0]!r}")
    values.update(start_values)
    return slave_class.core_config(SimpleNamespace(**values))


def run_monolithic(scenario: Scenario, cores: Cores | None = None) -> dict[str, np.ndarray]:
    """Run ``scenario`` (Gauss-Seidel) without FMI on ``cores`` (default: the installed sources, see
    :mod:`cosim.run.cores` for the FMUs'); columns named as the master's (``plant.phi``, ...)."""
    if scenario.coupling != "gauss-seidel":
        raise ValueError("the monolithic loop reproduces the Gauss-Seidel coupling only")
    cores = installed_cores() if cores is None else cores
    PlantCore, PlantSlave, ControllerCore = cores.PlantCore, cores.PlantSlave, cores.ControllerCore
    ControllerSlave, sample_times = cores.ControllerSlave, cores.sample_times
    plant = PlantCore(config_from_start_values(PlantSlave, scenario.start_values.get("plant", {})))
    controller_config = config_from_start_values(ControllerSlave, scenario.start_values.get("controller", {}))
    signals = [(s.target.variable, s) for s in scenario.signals if s.target.component == "plant"]
    t0, h = scenario.start_time, scenario.step_size
    for name, signal in signals:
        setattr(plant, name, signal.value_at(t0))
    plant.reset_actuators_to_inputs()
    controller = ControllerCore(controller_config, plant.phi_m, plant.psi_m, plant.omega_main, plant.omega_tail)
    columns = (["time"] + [f"controller.{n}" for n in ControllerCore.OUTPUTS]
               + [f"plant.{n}" for n in PlantSlave.OUTPUTS])
    data = np.empty((scenario.steps + 1, len(columns)))

    def record(k: int, t: float) -> None:
        data[k] = [t, *(getattr(controller, n) for n in ControllerCore.OUTPUTS),
                   *(getattr(plant, n) for n in PlantSlave.OUTPUTS)]

    record(0, t0)
    for k in range(scenario.steps):
        t = t0 + k * h
        measured = plant.phi_m, plant.psi_m, None, plant.omega_main, plant.omega_tail
        for sample_time in sample_times(t0, t, h, controller_config.T_s):
            controller.sample(sample_time, *measured)
        plant.u_main, plant.u_tail = controller.u_main, controller.u_tail
        for name, signal in signals:
            setattr(plant, name, signal.value_at(t))
        plant.advance(h)
        record(k + 1, t0 + (k + 1) * h)
    return {name: data[:, i] for i, name in enumerate(columns)}
