"""The variable tables both FMUs register: the plant's physical and rotor parameters, which the controller
declares again, with the same names, units and defaults, as its nominal model."""

from __future__ import annotations

from ..model.parameters import DEFAULTS, ROTOR_DEFAULTS
from .slave_base import POSITIVE_MIN, Var, param

NOMINAL = DEFAULTS.plant
"""The packaged parameter set (``fmu_plant/model/data/parameters.toml``): the parameters' start values."""

_RATES = "; with the others, the model's rates at most MAX_RATE = 1e6 1/s"
_J_PHI = "; J_z + 2 m_cw l_cw^2 must be positive"
_POSITIVE = "; positive" + _RATES

PHYSICAL_PARAMETERS: tuple[Var, ...] = (
    param("m_m", NOMINAL.m_m, "Point mass at the main rotor" + _POSITIVE, "kg", min=POSITIVE_MIN),
    param("m_t", NOMINAL.m_t, "Point mass at the tail rotor" + _POSITIVE, "kg", min=POSITIVE_MIN),
    param("m_cw", NOMINAL.m_cw, "Mass of each of the two counterweights" + _J_PHI, "kg", min=0.0),
    param("l_m", NOMINAL.l_m, "Distance of the main rotor from the pivot" + _POSITIVE, "m", min=POSITIVE_MIN),
    param("l_t", NOMINAL.l_t, "Distance of the tail rotor from the pivot" + _POSITIVE, "m", min=POSITIVE_MIN),
    param("l_cw", NOMINAL.l_cw, "Length of the counterweight levers" + _J_PHI, "m", min=0.0),
    param("J_x", NOMINAL.J_x, "Beam inertia about its body-fixed x-axis" + _RATES, "kg.m2", min=0.0),
    param("J_z", NOMINAL.J_z, "Beam inertia about its body-fixed z-axis" + _J_PHI, "kg.m2", min=0.0),
    param("c_phi", NOMINAL.c_phi, "Azimuth viscous damping (paper Table 1); c_phi / J_phi at most 1e6 1/s",
          "N.m.s/rad", min=0.0),
    param("c_psi", NOMINAL.c_psi, "Pitch viscous damping (paper Table 1); c_psi / J_psi at most 1e6 1/s",
          "N.m.s/rad", min=0.0),
    param("k_phi", NOMINAL.k_phi, "Cable restoring stiffness on the azimuth (paper Table 1); sqrt(k_phi / J_phi) "
          "at most 1e6 1/s", "N.m/rad", min=0.0),
    param("k_psi", NOMINAL.k_psi, "Pitch spring stiffness; 0, as no physical spring exists (ERRATA 2); "
          "sqrt(k_psi / J_psi) at most 1e6 1/s", "N.m/rad", min=0.0),
    param("g", NOMINAL.g, "Gravitational acceleration" + _POSITIVE, "m/s2", min=POSITIVE_MIN),
)
"""The paper's physical parameters; the controller declares the same names as its nominal model."""

_LAG = ("; positive; with rotor_model = 1 the rotor's shortest lag (on its table's steepest segment) must be at "
        "least max_substep / 2.5 in the plant and T_s in the controller")
ROTOR_PARAMETERS: tuple[Var, ...] = (
    param("K_main", ROTOR_DEFAULTS.K_main,
          "Main rotor speed gain K of dw/dt = K (u - u_ss(w)), with rotor_model = 1" + _LAG, "rpm/s",
          min=POSITIVE_MIN),
    param("K_tail", ROTOR_DEFAULTS.K_tail,
          "Tail rotor speed gain K of dw/dt = K (u - u_ss(w)), with rotor_model = 1" + _LAG, "rpm/s",
          min=POSITIVE_MIN),
    param("k_react_main", ROTOR_DEFAULTS.k_react_main,
          "Main motor reaction torque on the azimuth, k_react_main u_main cos(psi), with rotor_model = 1", "N.m"),
    param("k_react_tail", ROTOR_DEFAULTS.k_react_tail,
          "Tail motor reaction torque on the pitch, k_react_tail u_tail, with rotor_model = 1", "N.m"),
)
"""The vendor's rotor model (fmu_plant/model/rotor.py); the controller declares the same names as its nominal model."""
