"""The one error of a campaign that cannot start or go on (other than a malformed campaign file)."""

from __future__ import annotations

from ..run.master import CosimError


class SweepError(CosimError):
    """One line: a missing Dask, an unreachable scheduler, a worker that died, a folder in use."""


class RunLost(RuntimeError):
    """One run that no worker could finish (its process died every time): recorded as a failed run."""
