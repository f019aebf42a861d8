"""The FMUs a campaign runs: their variables (to check a campaign and find nominal values), their digest
(to tell whether results came from these FMUs), and their bytes (for workers without this file system)."""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy import read_model_description

from ..common.archive import check_archive
from ..common.errors import ConfigError
from ..common.fmi_values import FmiValueError, fmi_value
from ..common.paths import artifacts_dir
from ..run.master import CosimError
from ..system.description import SYSTEM_FILE, Endpoint, SystemDescription, load_system
from .campaign import Campaign


@dataclass(frozen=True)
class FmuBundle:
    """The FMU files by name, and the digest of all of them."""

    files: tuple[tuple[str, bytes], ...]
    digest: str


@dataclass(frozen=True)
class FmuSet:
    """The system's FMUs in one folder, with every component's model variables by name."""

    folder: Path
    system: SystemDescription
    variables: dict[str, dict[str, Any]]
    bundle: FmuBundle

    def check(self, campaign: Campaign) -> None:
        """A :class:`ConfigError` naming the first campaign key the FMUs cannot honour."""
        where = campaign.name
        for spec in campaign.parameters:
            key = f"parameters.{spec.target}"
            variable = self.variable(spec.target)
            if variable is None or variable.causality != "parameter":
                raise ConfigError(f"{where}: key {key!r}: {spec.target.component} has no parameter "
                                  f"{spec.target.variable!r}")
            if spec.quantity.kind != "fixed" and variable.type != "Real":
                raise ConfigError(f"{where}: key {key!r}: {variable.type} parameters can only be fixed")
            if spec.quantity.kind == "fixed":
                try:
                    fmi_value(variable, spec.quantity.a)
                except FmiValueError as error:
                    raise ConfigError(f"{where}: key {key!r}: {error}") from None
        fed = {str(c.target) for c in self.system.connections}
        for i, disturbance in enumerate(campaign.disturbances):
            variable = self.variable(disturbance.target)
            if variable is None or variable.causality != "input" or str(disturbance.target) in fed:
                raise ConfigError(f"{where}: key 'disturbances[{i}].to': {disturbance.target} is not an "
                                  "unconnected input")

    def variable(self, endpoint: Endpoint) -> Any:
        """The model variable ``component.variable``, ``None`` if there is none."""
        return self.variables.get(endpoint.component, {}).get(endpoint.variable)

    def default(self, endpoint: Endpoint) -> float:
        """The FMU's start value of a Real variable."""
        return float(self.variable(endpoint).start)


def load_fmus(fmu_dir: Path | None = None, system: SystemDescription | None = None) -> FmuSet:
    """Read the system's FMUs from ``fmu_dir`` (default: the artifacts folder)."""
    folder = artifacts_dir() if fmu_dir is None else Path(fmu_dir)
    system = load_system(SYSTEM_FILE) if system is None else system
    variables, files = {}, []
    for component in system.components:
        path = folder / component.fmu
        if not path.is_file():
            raise CosimError(f"{component.name}: {path} does not exist (run 'tras-cosim build' first)")
        check_archive(path)
        variables[component.name] = {v.name: v for v in read_model_description(str(path)).modelVariables}
        files.append((component.fmu, path.read_bytes()))
    files = sorted(set(files))
    digest = hashlib.sha256()
    for name, content in files:
        digest.update(name.encode() + b"\0" + hashlib.sha256(content).digest())
    return FmuSet(folder, system, variables, FmuBundle(tuple(files), digest.hexdigest()))


def materialize(bundle: FmuBundle) -> Path:
    """A local folder holding the bundle's FMUs, written once per machine and digest."""
    folder = Path(tempfile.gettempdir()) / f"tras-cosim-fmus-{bundle.digest[:16]}"
    folder.mkdir(exist_ok=True)
    for name, content in bundle.files:
        path = folder / name
        if not path.is_file() or path.read_bytes() != content:
            staging = folder / f".{name}.{os.getpid()}"
            staging.write_bytes(content)
            os.replace(staging, path)
    return folder
