"""Each run's scenario file in a campaign's folder, and the command that replays a run alone from it."""

from __future__ import annotations

import shlex
from pathlib import Path

RUNS_DIR = "runs"
"""The folder of the run files inside a campaign's output folder."""


def run_file(out_dir: Path, index: int) -> Path:
    """Where run ``index``'s scenario file is."""
    return Path(out_dir) / RUNS_DIR / f"run-{index:05d}.toml"


def replay_command(out_dir: Path, index: int, fmu_dir: Path | None = None) -> str:
    """The shell command that replays run ``index`` alone through the master."""
    command = ["tras-cosim", "run", str(run_file(out_dir, index)),
               "--out", str(Path(out_dir) / "replay" / f"run-{index:05d}")]
    if fmu_dir is not None:
        command += ["--fmu-dir", str(fmu_dir)]
    return shlex.join(command)
