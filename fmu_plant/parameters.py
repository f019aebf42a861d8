"""The packaged TRAS parameter set, read from ``data/parameters.toml``.

Symbols follow the paper (Butt and Aschemann); SI units throughout.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent / "data"
PARAMETERS_FILE = DATA_DIR / "parameters.toml"
ROTORS_FILE = DATA_DIR / "rotors.toml"


@dataclass(frozen=True)
class TrasParameters:
    """Physical parameters of eqs. (8)-(14).

    Masses in kg, lengths in m, inertias in kg.m2, dampings in N.m.s/rad, stiffnesses in N.m/rad, g in m/s2.
    """

    m_m: float
    m_t: float
    m_cw: float
    l_m: float
    l_t: float
    l_cw: float
    J_x: float
    J_z: float
    c_phi: float
    c_psi: float
    k_phi: float
    k_psi: float
    g: float

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Field names in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    def replace(self, **changes: float) -> TrasParameters:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def problems(self) -> list[str]:
        """Physically impossible values, each as 'name = value: reason'; empty when all are plausible."""
        found = []
        for name in self.names():
            value = getattr(self, name)
            if not math.isfinite(value):
                found.append(f"{name} = {value!r}: must be finite")
        for name in ("m_m", "m_t", "l_m", "l_t", "g"):
            if getattr(self, name) <= 0.0:
                found.append(f"{name} = {getattr(self, name)!r}: must be positive")
        for name in ("m_cw", "l_cw", "J_x", "J_z", "c_phi", "c_psi", "k_phi", "k_psi"):
            if getattr(self, name) < 0.0:
                found.append(f"{name} = {getattr(self, name)!r}: must not be negative")
        if self.J_z + 2.0 * self.m_cw * self.l_cw**2 <= 0.0:
            found.append("J_z + 2 m_cw l_cw^2 must be positive: J_phi vanishes at psi = pi/2")
        return found


@dataclass(frozen=True)
class ReferenceRanges:
    """Where references should stay (rad): psi near +-pi/2 makes the tail torque vanish."""

    phi_min: float
    phi_max: float
    psi_min: float
    psi_max: float


@dataclass(frozen=True)
class RotorConstants:
    """The vendor's rotor model (``data/rotors.toml``): speed gains K in rpm/s per unit PWM, reaction torques
    k_react in N.m per unit PWM."""

    K_main: float
    K_tail: float
    k_react_main: float
    k_react_tail: float


def load_rotor_constants(path: Path = ROTORS_FILE) -> RotorConstants:
    """Read a rotor file laid out like the packaged ``rotors.toml``."""
    with open(path, "rb") as stream:
        rotors = tomllib.load(stream)["rotors"]
    return RotorConstants(**{f.name: float(rotors[f.name]) for f in dataclasses.fields(RotorConstants)})


@dataclass(frozen=True)
class ParameterFile:
    """Everything in ``parameters.toml``."""

    plant: TrasParameters
    u_min: float
    u_max: float
    tau_main: float
    tau_tail: float
    encoder_counts: int
    sample_time: float
    ranges: ReferenceRanges


def load_parameter_file(path: Path = PARAMETERS_FILE) -> ParameterFile:
    """Read a parameter file laid out like the packaged ``parameters.toml``."""
    with open(path, "rb") as stream:
        data = tomllib.load(stream)
    plant = TrasParameters(**{name: float(data["plant"][name]) for name in TrasParameters.names()})
    actuators, sensors, ranges = data["actuators"], data["sensors"], data["ranges"]
    return ParameterFile(
        plant=plant,
        u_min=float(actuators["u_min"]),
        u_max=float(actuators["u_max"]),
        tau_main=float(actuators["tau_main"]),
        tau_tail=float(actuators["tau_tail"]),
        encoder_counts=int(sensors["encoder_counts_per_rev"]),
        sample_time=float(sensors["sample_time"]),
        ranges=ReferenceRanges(**{k: float(ranges[k]) for k in ("phi_min", "phi_max", "psi_min", "psi_max")}),
    )


DEFAULTS = load_parameter_file()
"""The packaged parameter set, loaded once at import."""
ROTOR_DEFAULTS = load_rotor_constants()
"""The packaged vendor rotor model, loaded once at import."""
