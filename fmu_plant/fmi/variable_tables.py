"""The variable tables both FMUs register: the plant's physical and rotor parameters, which the controller
declares again, with the same names, units and defaults, as its nominal model."""

from __future__ import annotations

from ..model.parameters import DEFAULTS, ROTOR_DEFAULTS
from .slave_base import Var, param

NOMINAL = DEFAULTS.plant
"""The packaged parameter set (``fmu_plant/model/data/parameters.toml``): the parameters' start values."""

PHYSICAL_PARAMETERS: tuple[Var, ...] = (
    param("m_m", NOMINAL.m_m, "Point mass at the main rotor", "kg", min=0.0),
    param("m_t", NOMINAL.m_t, "Point mass at the tail rotor", "kg", min=0.0),
    param("m_cw", NOMINAL.m_cw, "Mass of each of the two counterweights", "kg", min=0.0),
    param("l_m", NOMINAL.l_m, "Distance of the main rotor from the pivot", "m", min=0.0),
    param("l_t", NOMINAL.l_t, "Distance of the tail rotor from the pivot", "m", min=0.0),
    param("l_cw", NOMINAL.l_cw, "Length of the counterweight levers", "m", min=0.0),
    param("J_x", NOMINAL.J_x, "Beam inertia about its body-fixed x-axis", "kg.m2", min=0.0),
    param("J_z", NOMINAL.J_z, "Beam inertia about its body-fixed z-axis", "kg.m2", min=0.0),
    param("c_phi", NOMINAL.c_phi, "Azimuth viscous damping (paper Table 1)", "N.m.s/rad", min=0.0),
    param("c_psi", NOMINAL.c_psi, "Pitch viscous damping (paper Table 1)", "N.m.s/rad", min=0.0),
    param("k_phi", NOMINAL.k_phi, "Cable restoring stiffness on the azimuth (paper Table 1)", "N.m/rad", min=0.0),
    param("k_psi", NOMINAL.k_psi, "Pitch spring stiffness; 0, as no physical spring exists (ERRATA 2)",
          "N.m/rad", min=0.0),
    param("g", NOMINAL.g, "Gravitational acceleration", "m/s2", min=0.0),
)
"""The paper's physical parameters; the controller declares the same names as its nominal model."""

ROTOR_PARAMETERS: tuple[Var, ...] = (
    param("K_main", ROTOR_DEFAULTS.K_main,
          "Main rotor speed gain K of dw/dt = K (u - u_ss(w)), with rotor_model = 1", "rpm/s", min=0.0),
    param("K_tail", ROTOR_DEFAULTS.K_tail,
          "Tail rotor speed gain K of dw/dt = K (u - u_ss(w)), with rotor_model = 1", "rpm/s", min=0.0),
    param("k_react_main", ROTOR_DEFAULTS.k_react_main,
          "Main motor reaction torque on the azimuth, k_react_main u_main cos(psi), with rotor_model = 1", "N.m"),
    param("k_react_tail", ROTOR_DEFAULTS.k_react_tail,
          "Tail motor reaction torque on the pitch, k_react_tail u_tail, with rotor_model = 1", "N.m"),
)
"""The vendor's rotor model (fmu_plant/model/rotor.py); the controller declares the same names as its nominal model."""
