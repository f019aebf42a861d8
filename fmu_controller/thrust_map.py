"""The controller's own inverse thrust map: force (N) to normalised PWM (1), saturated to [u_min, u_max].

Each rotor's map is a lookup table of its own resolution, sampled from the vendor characteristic (thrust and
speed) at ``points`` equidistant PWM values. Like an identified map, it need not match the plant's table between
its nodes; the EKF's disturbance estimates absorb the difference.
"""

from __future__ import annotations

from fmu_plant.model.parameters import DEFAULTS
from fmu_plant.model.thrust import Interpolant, RotorCharacteristics, RotorTable


def resample(table: RotorTable, points: int, u_min: float = DEFAULTS.u_min,
              u_max: float = DEFAULTS.u_max) -> RotorTable:
    """``table`` sampled at ``points`` (>= 2) equidistant PWM values from ``u_min`` to ``u_max``."""
    u = tuple(u_min + (u_max - u_min) * j / (points - 1) for j in range(points))
    return RotorTable(u, tuple(table.force_at(x) for x in u), tuple(table.speed_at(x) for x in u))


class InverseThrustMap:
    """One rotor's force-to-PWM lookup table, and the table's other maps the controller uses every sample (each
    an :class:`~fmu_plant.model.thrust.Interpolant` of this map's own: force (N), PWM (1), speed (rpm))."""

    __slots__ = ("table", "force_min", "force_max", "force_at_zero", "speed_at_zero", "pwm_for", "speed_at",
                 "speed_for", "pwm_for_speed", "force_at_speed")

    def __init__(self, table: RotorTable) -> None:
        self.table = table
        self.force_min, self.force_max = table.force_min, table.force_max
        self.force_at_zero = table.force_at(0.0)
        self.speed_at_zero = table.speed_at(0.0)
        u, force, speed = table.u, table.force, table.speed
        self.pwm_for, self.speed_at = Interpolant(force, u), Interpolant(u, speed)
        self.speed_for, self.pwm_for_speed = Interpolant(force, speed), Interpolant(speed, u)
        self.force_at_speed = Interpolant(speed, force)

    def command(self, force: float) -> tuple[float, float, bool]:
        """(PWM, force applied at that PWM in N, saturated?) for the demanded ``force`` (N).

        The table's inverse is exact on its range, so the applied force is the demand clipped to it.
        """
        if force <= self.force_min:
            return self.table.u[0], self.force_min, True
        if force >= self.force_max:
            return self.table.u[-1], self.force_max, True
        return self.pwm_for.at(force), force, False


class ControllerThrustMaps:
    """The inverse maps of both rotors: main rotor for F_psi, tail rotor for F_phi."""

    __slots__ = ("main", "tail")

    def __init__(self, rotors: RotorCharacteristics, points: int) -> None:
        self.main = InverseThrustMap(resample(rotors.main, points))
        self.tail = InverseThrustMap(resample(rotors.tail, points))
