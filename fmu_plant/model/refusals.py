"""The one exception a core raises for a step it will not take (the FMUs answer it with fmi2Discard)."""


class StepRefused(ValueError):
    """A step refused, with a one-line reason that names the value and the limit, or the diverged state."""
