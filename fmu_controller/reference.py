"""Reference trajectories: rest-to-rest quintic moves, C2-continuous, per axis.

A move goes from the level reached before it to ``target`` (rad) between ``start`` and ``start +
duration`` (s) along x(tau) = x0 + (target - x0) (10 tau^3 - 15 tau^4 + 6 tau^5), tau = (t - start) /
duration, so position, rate and acceleration are continuous and rate and acceleration vanish at both ends.
A move with duration 0 is unused. The first move starts from the pose given to :meth:`AxisReference.start`
(the measured pose at activation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Move:
    """One rest-to-rest move: start time (s), target angle (rad), duration (s; 0 = unused)."""

    start: float
    target: float
    duration: float

    @property
    def used(self) -> bool:
        """Whether the move takes part in the trajectory."""
        return self.duration > 0.0

    @property
    def end(self) -> float:
        """The time the move arrives at its target (s)."""
        return self.start + self.duration


Reference = tuple[float, float, float, float, float, float]
"""Both axes' references, (phi, dphi, ddphi, psi, dpsi, ddpsi) in rad, rad/s, rad/s2: a tuple of fixed length, which
compiled code passes unboxed."""

FIELDS = ("start", "target", "duration")
"""The fields of a :class:`Move`, in the order of the FMU parameters ``<axis>_move<i>_<field>``."""


def move_problems(axis: str, moves: tuple[Move, ...], t_on: float, low: float, high: float) -> list[str]:
    """Invalid moves of one axis, each as 'name = value: reason' with the FMU parameter names.

    All values must be finite and durations >= 0; used moves must start at or after ``t_on``, follow one
    another without overlap, and aim inside [low, high] (rad).
    """
    found = []
    previous_end, previous_name = t_on, "t_on"
    for i, move in enumerate(moves, start=1):
        name = f"{axis}_move{i}"
        bad = [field for field in FIELDS if not math.isfinite(getattr(move, field))]
        found += [f"{name}_{field} = {getattr(move, field)!r}: must be finite" for field in bad]
        if bad:
            continue
        if move.duration < 0.0:
            found.append(f"{name}_duration = {move.duration!r}: must not be negative")
        if not move.used:
            continue
        if not low <= move.target <= high:
            found.append(f"{name}_target = {move.target!r}: outside the reference range [{low}, {high}] rad")
        if move.start < previous_end:
            found.append(f"{name}_start = {move.start!r}: before {previous_name} ({previous_end!r} s); "
                         "moves must be ordered, not overlap, and start at or after t_on")
        previous_end, previous_name = move.end, f"the end of {name}"
    return found


class AxisReference:
    """The reference of one axis: angle (rad), rate (rad/s) and acceleration (rad/s2) at time t (s)."""

    __slots__ = ("moves", "origin")

    def __init__(self, moves: tuple[Move, ...]) -> None:
        self.moves = tuple(m for m in moves if m.used)
        self.origin = 0.0

    def start(self, origin: float) -> None:
        """Set the angle (rad) that the first move starts from."""
        self.origin = origin

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """(angle, rate, acceleration) of the reference at time ``t``."""
        level = self.origin
        for move in self.moves:
            if t >= move.end:
                level = move.target
                continue
            if t <= move.start:
                break
            T = move.duration
            tau = (t - move.start) / T
            d = move.target - level
            tau2 = tau * tau
            return (level + d * tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)),
                    d * 30.0 * tau2 * (1.0 - tau) * (1.0 - tau) / T,
                    d * 60.0 * tau * (1.0 + tau * (-3.0 + 2.0 * tau)) / (T * T))
        return level, 0.0, 0.0


class ReferenceGenerator:
    """Both axes' references, started from the measured pose at activation."""

    __slots__ = ("phi", "psi")

    def __init__(self, phi_moves: tuple[Move, ...], psi_moves: tuple[Move, ...]) -> None:
        self.phi = AxisReference(phi_moves)
        self.psi = AxisReference(psi_moves)

    def start(self, phi_0: float, psi_0: float) -> None:
        """Start both axes from the pose (phi_0, psi_0) in rad."""
        self.phi.start(phi_0)
        self.psi.start(psi_0)

    def evaluate(self, t: float) -> Reference:
        """(phi, dphi, ddphi, psi, dpsi, ddpsi) of the reference at time ``t`` (rad, rad/s, rad/s2)."""
        phi, dphi, ddphi = self.phi.evaluate(t)
        psi, dpsi, ddpsi = self.psi.evaluate(t)
        return phi, dphi, ddphi, psi, dpsi, ddpsi

    def snapshot(self) -> list[float]:
        """The generator's state: the start pose (rad)."""
        return [self.phi.origin, self.psi.origin]

    def restore(self, state: list[float]) -> None:
        """Inverse of :meth:`snapshot`."""
        self.start(float(state[0]), float(state[1]))
