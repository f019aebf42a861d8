"""The declarative system description (``cosim/system/system.toml``): components and their connections."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..common.errors import ConfigError
from ..common.toml_input import read_toml

SYSTEM_FILE = Path(__file__).resolve().parent / "system.toml"


@dataclass(frozen=True)
class Endpoint:
    """A variable of a component, written ``component.variable``."""

    component: str
    variable: str

    @classmethod
    def parse(cls, text: str, where: str) -> Endpoint:
        component, dot, variable = str(text).partition(".")
        if not (dot and component and variable):
            raise ConfigError(f"{where}: expected 'component.variable', got {text!r}")
        return cls(component, variable)

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}"


@dataclass(frozen=True)
class Component:
    """One FMU instance: its instance name and the FMU's file name in the artifacts folder."""

    name: str
    fmu: str


@dataclass(frozen=True)
class Connection:
    """An output of one component feeding an input of another."""

    source: Endpoint
    target: Endpoint


@dataclass(frozen=True)
class SystemDescription:
    """Components in Gauss-Seidel order, and connections."""

    name: str
    description: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]

    def component(self, name: str) -> Component:
        for component in self.components:
            if component.name == name:
                return component
        raise ConfigError(f"system {self.name}: no component named {name!r}")

    def inputs_of(self, name: str) -> list[Connection]:
        """The connections that feed component ``name``."""
        return [c for c in self.connections if c.target.component == name]


def load_system(path: Path = SYSTEM_FILE) -> SystemDescription:
    """Read and check a system description."""
    where = Path(path).name
    data = read_toml(path)
    unknown = set(data) - {"name", "description", "components", "connections"}
    if unknown:
        raise ConfigError(f"{where}: unknown key {sorted(unknown)[0]!r}")
    components = []
    for i, entry in enumerate(data.get("components", [])):
        if set(entry) != {"name", "fmu"}:
            raise ConfigError(f"{where}: components[{i}] needs exactly the keys 'name' and 'fmu'")
        components.append(Component(str(entry["name"]), str(entry["fmu"])))
    if not components:
        raise ConfigError(f"{where}: 'components' is missing or empty")
    names = [c.name for c in components]
    connections = []
    for i, entry in enumerate(data.get("connections", [])):
        if set(entry) != {"from", "to"}:
            raise ConfigError(f"{where}: connections[{i}] needs exactly the keys 'from' and 'to'")
        connection = Connection(Endpoint.parse(entry["from"], f"{where}: connections[{i}].from"),
                                Endpoint.parse(entry["to"], f"{where}: connections[{i}].to"))
        for key, end in (("from", connection.source), ("to", connection.target)):
            if end.component not in names:
                raise ConfigError(f"{where}: connections[{i}].{key}: no component named {end.component!r}")
        connections.append(connection)
    targets = [str(c.target) for c in connections]
    if len(set(targets)) != len(targets):
        raise ConfigError(f"{where}: an input is fed by two connections")
    return SystemDescription(str(data.get("name", "system")), str(data.get("description", "")),
                             tuple(components), tuple(connections))
