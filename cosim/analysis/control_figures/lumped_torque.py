"""The torque z_hat should approach: what the controller's nominal model does not explain, from the plant's truth.

The controller's EKF models each axis as ``J ddq = (nominal terms with the force it believes applied) + z``
(:mod:`fmu_plant.model.tras_model`), so the torque its estimate z_hat should approach is

    z_lumped = J_nominal(psi) (ddq_true - ddq_nominal(z = 0))

with ddq_true the plant's own accelerations (its true parameters, the thrust it really applies, the injected
torques) and ddq_nominal the controller's model at the same true state with the thrust its own inverse thrust
map gives for the PWM sent. Both from the recorded outputs: the true state and thrust of the plant, the PWM of
the controller, the parameters of both in ``run.json``. It is defined for the paper's rotor model (static
thrust, ``rotor_model = 0`` and no thrust lag on both FMUs); elsewhere :func:`lumped_torque` returns None.
"""

from __future__ import annotations

import hashlib

import numpy as np

from cosim.run.results_io import RunData
from fmu_controller.thrust_map import resample
from fmu_plant.model.parameters import TrasParameters
from fmu_plant.model.thrust import VENDOR_TABLES
from fmu_plant.model.tras_model import TrasModel

AXES = ("phi", "psi")
_LAST: dict[bytes, dict[str, np.ndarray] | None] = {}
"""The last run's lumped torque by a digest of its data: a report computes it once for three uses."""


def _model(values: dict) -> TrasModel:
    return TrasModel(TrasParameters(**{name: float(values[name]) for name in TrasParameters.names()}))


def applies(run: RunData) -> bool:
    """Whether the lumped torque is defined for this run: static thrust on both FMUs."""
    plant, controller = run.meta["parameters"]["plant"], run.meta["parameters"]["controller"]
    return (plant.get("rotor_model", 0) == 0 and controller.get("rotor_model", 0) == 0
            and plant.get("tau_main", 0.0) == 0.0 and plant.get("tau_tail", 0.0) == 0.0)


def _pwm_behind(run: RunData, rotor: str, force: np.ndarray, scale: float) -> np.ndarray:
    """The PWM that produced the plant's thrust at each row: the controller's PWM of the same row or of the
    row before (which, depends on the coupling), the one whose table thrust matches the recorded thrust."""
    u = run[f"controller.u_{rotor}"]
    table = getattr(VENDOR_TABLES, rotor)
    candidates = [u, np.r_[u[:1], u[:-1]]]
    misses = [np.nanmax(np.abs(scale * np.interp(c, table.u, table.force) - force)) for c in candidates]
    return candidates[int(np.argmin(misses))]


def lumped_torque(run: RunData) -> dict[str, np.ndarray] | None:
    """``{"phi": z, "psi": z}`` in N.m at every recorded row, or None where it is not defined (:func:`applies`)."""
    if not applies(run):
        return None
    key = hashlib.blake2b(run.data.tobytes() + repr(run.meta["parameters"]).encode(), digest_size=16).digest()
    if key not in _LAST:
        _LAST.clear()
        _LAST[key] = _compute(run)
    return _LAST[key]


def _compute(run: RunData) -> dict[str, np.ndarray]:
    plant_values, controller_values = run.meta["parameters"]["plant"], run.meta["parameters"]["controller"]
    true_model, nominal = _model(plant_values), _model(controller_values)
    points = int(controller_values.get("thrust_map_points", 21))
    state = [run[f"plant.{name}"] for name in ("phi", "dphi", "psi", "dpsi")]
    disturbance = [run.injected(f"plant.tau_dist_{axis}") for axis in AXES]
    disturbance = [np.zeros_like(state[0]) if d is None else d for d in disturbance]
    true_force = {"tail": run["plant.F_phi"], "main": run["plant.F_psi"]}
    believed = {}
    for rotor in ("tail", "main"):
        scale = float(plant_values.get(f"thrust_scale_{rotor}", 1.0))
        pwm = _pwm_behind(run, rotor, true_force[rotor], scale)
        table = resample(getattr(VENDOR_TABLES, rotor), points)
        believed[rotor] = np.interp(pwm, table.u, table.force)  # the map's piecewise-linear force at the PWM
    rows = zip(*(s.tolist() for s in state), true_force["tail"].tolist(), true_force["main"].tolist(),
               disturbance[0].tolist(), disturbance[1].tolist(), believed["tail"].tolist(), believed["main"].tolist(),
               strict=True)
    z = []
    for phi, dphi, psi, dpsi, F_phi, F_psi, tau_phi, tau_psi, F_phi_model, F_psi_model in rows:
        true_phi, true_psi = true_model.accelerations(phi, dphi, psi, dpsi, F_phi, F_psi, tau_phi, tau_psi)
        model_phi, model_psi = nominal.accelerations(phi, dphi, psi, dpsi, F_phi_model, F_psi_model)
        z.append((nominal.J_phi(psi) * (true_phi - model_phi), nominal.J_psi * (true_psi - model_psi)))
    lumped = np.array(z)
    return {"phi": lumped[:, 0], "psi": lumped[:, 1]}
