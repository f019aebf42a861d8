"""The README's Python recipes run as written: the plant FMU alone from plain fmpy (``simulate_fmu`` with an
input array), in a folder laid out like the checkout (``artifacts/`` from the working tree)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

from cosim.common.paths import PROJECT_ROOT
from fmu_plant.model.thrust import VENDOR_TABLES

README = PROJECT_ROOT / "README.md"
REST_PSI = -0.491
"""rad: the plant's rest pitch, atan2(-a, b), where the run starts."""


def python_block(name: str) -> str:
    """The fenced Python block that follows ``<!-- test: name -->`` in the README."""
    match = re.search(rf"<!-- test: {re.escape(name)} -->\n```python\n(.*?)```", README.read_text(), re.DOTALL)
    assert match, f"README.md has no Python block marked 'test: {name}'"
    return match.group(1)


def test_the_plant_alone_from_plain_fmpy(plant_fmu: Path, tmp_path: Path) -> None:
    (tmp_path / "artifacts").mkdir()
    shutil.copyfile(plant_fmu, tmp_path / "artifacts" / plant_fmu.name)
    done = subprocess.run([sys.executable, "-c", python_block("plain-fmpy")], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    found = re.fullmatch(r"psi from (\S+) to (\S+) rad, F_psi (\S+) N\n", done.stdout)
    assert found, done.stdout
    start, end, force = map(float, found.groups())
    assert round(start, 3) == REST_PSI  # the run starts at rest: the default psi_0
    assert end > 0.0  # PWM 0.4 is above hover (0.30 holds psi = 0): the beam rises
    assert force == round(VENDOR_TABLES.main.force_at(0.4), 4)  # the static table's thrust at the held PWM
