"""Reading a results folder written by the master: ``results.csv`` and ``run.json``."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..common.errors import ConfigError


@dataclass(frozen=True)
class RunData:
    """One run's recorded columns and metadata."""

    folder: Path
    columns: list[str]
    data: np.ndarray
    meta: dict[str, Any]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    @property
    def status(self) -> str:
        """'completed', or why the run stopped early: 'interrupted', 'diverged', 'failed', 'output failed'."""
        return str(self.meta.get("status", "completed"))

    @property
    def partial(self) -> bool:
        """True for a run that stopped before its stop time: the rows cover only part of the scenario."""
        return self.status != "completed"

    @property
    def t_on(self) -> float:
        """The controller's activation time (s), as the FMU had it."""
        return float(self.meta["parameters"]["controller"]["t_on"])

    def injected(self, target: str) -> np.ndarray | None:
        """The scenario signal driving ``target`` (e.g. ``plant.tau_dist_phi``) at every sample, if any."""
        for signal in self.meta.get("signals", []):
            if signal["to"] == target:
                index = np.searchsorted(signal["times"], self["time"] + 1e-12, side="right") - 1
                return np.asarray(signal["values"])[np.maximum(index, 0)]
        return None


def read_run(folder: Path) -> RunData:
    """Load ``results.csv`` and ``run.json`` from ``folder``; a ConfigError says what is missing."""
    folder = Path(folder)
    csv_path, meta_path = folder / "results.csv", folder / "run.json"
    for path in (csv_path, meta_path):
        if not path.is_file():
            raise ConfigError(f"{folder}: no {path.name} (is this a results folder of 'tras-cosim run'?)")
    with open(csv_path) as stream:
        columns = [name.strip().strip('"') for name in stream.readline().strip().split(",")]
    data = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[0] == 0:
        raise ConfigError(f"{csv_path}: no rows (the run stopped before its first step)")
    return RunData(folder, columns, data, json.loads(meta_path.read_text()))
