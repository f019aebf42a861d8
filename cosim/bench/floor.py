"""Build the benchmark's floor FMUs from built FMUs: the same archive with a trivial core (``floor_entry.py``).

The floor FMU keeps the FMU's binaries, modelDescription, GUID and resources, so its front, shared values,
slave base and private import are the real ones; only the entry script changes. It is named ``Floor<file>``.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..common.archive import read_zip, reproducible_zip

ENTRY = Path(__file__).resolve().parent / "floor_entry.py"


def build_floor_fmu(fmu: Path, dest: Path) -> Path:
    """The floor of ``fmu`` (a built TrasPlant or TrasController) as ``dest/Floor<name>.fmu``."""
    files = read_zip(fmu)
    module = files["resources/slavemodule.txt"].decode().strip()
    entry = f"resources/{module}.py"
    slave = files["modelDescription.xml"].split(b'modelName="', 1)[1].split(b'"', 1)[0].decode()
    files["resources/floor_real_entry.py"] = files[entry]
    files[entry] = ENTRY.read_bytes()
    files["resources/floor.json"] = json.dumps({"slave": slave}).encode()
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"Floor{fmu.name}"
    target.write_bytes(reproducible_zip(files, executable=lambda name: name.startswith("binaries/")))
    return target
