"""The PWM's range: both FMUs saturate a rotor's normalised PWM command to [-1, 1] with :func:`saturate`."""


def saturate(u: float) -> float:
    """Clip a normalised PWM command to [-1, 1]."""
    return -1.0 if u < -1.0 else 1.0 if u > 1.0 else u
