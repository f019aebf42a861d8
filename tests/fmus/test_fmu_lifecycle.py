"""Both FMUs over many lifetimes in one process, and across processes: memory per instantiation, saved
states restored elsewhere, and two builds of one FMU side by side."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from cosim.run.fmu_instance import FMI2_OK, FmuInstance

LEAK_CYCLES = 300
"""Instantiate/free cycles measured per FMU, after a warm-up of 30."""
MAX_GROWTH_KIB = 20.0
"""Allowed resident memory growth per cycle (KiB); pythonfmu itself leaks about 2 KiB per instantiation."""

ONE_LIFETIME = """
import json, os, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

def lifetime(md, folder, name):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1e-3)
    fmu.terminate()
    fmu.freeInstance()  # fmpy unloads the FMU's library here
"""
"""The start of the scripts below: one instantiate-to-free lifetime of an extracted FMU through fmpy."""

RSS_PER_CYCLE = ONE_LIFETIME + """
def rss():
    with open("/proc/self/statm") as stream:
        return int(stream.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

found = {}
for path in sys.argv[2:]:
    md, folder = read_model_description(path), extract(path)
    for _ in range(30):
        lifetime(md, folder, "leak")
    before = rss()
    for _ in range(int(sys.argv[1])):
        lifetime(md, folder, "leak")
    found[os.path.basename(path)] = (rss() - before) / 1024 / int(sys.argv[1])
print(json.dumps(found), flush=True)
os._exit(0)  # pythonfmu's interpreter finalisation may crash at exit (see the toolchain notes)
"""


@pytest.mark.slow
def test_instantiating_again_and_again_does_not_grow_the_process(plant_fmu: Path, controller_fmu: Path) -> None:
    # A class made per instantiation would keep a private copy of the packages alive each time (about
    # 255 KiB for the plant, 402 KiB for the controller).
    done = subprocess.run([sys.executable, "-c", RSS_PER_CYCLE, str(LEAK_CYCLES), str(plant_fmu), str(controller_fmu)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    growth = json.loads(done.stdout)
    assert set(growth) == {"TrasPlant.fmu", "TrasController.fmu"}
    assert all(kib <= MAX_GROWTH_KIB for kib in growth.values()), growth


FRESH_FOLDERS = ONE_LIFETIME + """
def mapped():
    with open("/proc/self/maps") as stream:
        return len({line.split()[-1] for line in stream if "pythonfmu-export" in line})

found = []
for _ in range(int(sys.argv[1])):
    for path in sys.argv[2:]:  # a fresh extraction every time, as fmpy.simulate_fmu does
        lifetime(read_model_description(path), extract(path), "fresh")
    found.append(mapped())
print(json.dumps(found), flush=True)
"""


@pytest.mark.slow
def test_an_fmu_loaded_from_fresh_folders_again_and_again_keeps_at_most_one_copy_mapped(plant_fmu: Path,
                                                                              controller_fmu: Path) -> None:
    """The C front unloads pythonfmu's library with itself: a load from a new folder leaves no copy of
    pythonfmu-export.so mapped (about 0.35 MiB each) for the life of the process."""
    done = subprocess.run([sys.executable, "-c", FRESH_FOLDERS, "12", str(plant_fmu), str(controller_fmu)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    # The first copy loaded in the process stays mapped; every later one is unloaded with its FMU.
    assert json.loads(done.stdout) == [1] * 12


RESTORE_AND_RUN = """
import json, sys
from cosim.run.fmu_instance import FmuInstance
instance = FmuInstance(sys.argv[1], "controller")  # no setupExperiment, no initialisation
fmu = instance.fmu
fmu.setFMUstate(fmu.deSerializeFMUstate(bytes.fromhex(sys.stdin.read())))
port = instance.real_port(["u_main", "u_tail", "psi_ref", "phi_ref", "psi_hat"])
rows = []
for t, phi_m, psi_m in json.loads(sys.argv[2]):
    instance.set({"phi_m": phi_m, "psi_m": psi_m})
    assert instance.do_step(t, 1e-3) == 0
    port.read()
    rows.append(list(port.values))
print(json.dumps(rows), flush=True)
import os; os._exit(0)
"""


@pytest.mark.slow
def test_a_state_saved_in_one_process_continues_identically_in_a_fresh_one(controller_fmu: Path) -> None:
    start, steps = 0.0005, 300  # a sample grid half a sample off the default origin
    inputs = [(start + k * 1e-3, 0.01 * k / steps, -0.49 + 0.2 * k / steps) for k in range(2 * steps)]
    controller = FmuInstance(controller_fmu, "controller")
    try:
        controller.initialize(start, None, {"phi_m": 0.0, "psi_m": -0.49, "t_on": 0.05, "psi_move1_start": 0.1,
                                            "psi_move1_target": 0.0, "psi_move1_duration": 1.0})
        controller.exit_initialization()
        port = controller.real_port(["u_main", "u_tail", "psi_ref", "phi_ref", "psi_hat"])
        rows = []
        for t, phi_m, psi_m in inputs:
            if len(rows) == steps:
                state = controller.fmu.serializeFMUstate(controller.fmu.getFMUstate())
            controller.set({"phi_m": phi_m, "psi_m": psi_m})
            assert controller.do_step(t, 1e-3) == FMI2_OK
            port.read()
            rows.append(list(port.values))
    finally:
        controller.close()
    done = subprocess.run([sys.executable, "-c", RESTORE_AND_RUN, str(controller_fmu), json.dumps(inputs[steps:])],
                          input=bytes(state).hex(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == rows[steps:]  # differed by up to 2.5e-4 rad: the grid origin was lost
    assert len({row[2] for row in rows[steps:]}) == steps  # the pitch reference moves all along


def test_two_builds_of_one_fmu_keep_their_own_code_in_one_process(plant_fmu: Path, tmp_path: Path) -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(plant_fmu) as source, zipfile.ZipFile(buffer, "w") as out:
        for info in source.infolist():
            content = source.read(info)
            if info.filename == "resources/fmu_plant/model/data/parameters.toml":
                content = content.replace(b"m_m   = 0.31176", b"m_m   = 0.5")
            out.writestr(info, content)
    other = tmp_path / "TrasPlant.fmu"
    other.write_bytes(buffer.getvalue())
    first, second, again = (FmuInstance(path, "plant") for path in (plant_fmu, other, plant_fmu))
    try:
        for instance in (first, second, again):
            instance.initialize(0.0, None, {})
        assert [i.get(["m_m"])[0] for i in (first, second, again)] == [0.31176, 0.5, 0.31176]
    finally:
        for instance in (first, second, again):
            instance.close()
