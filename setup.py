"""The one build step pyproject.toml cannot declare: the wheel carries the released FMUs and SSP.

``artifacts/*.fmu`` and ``artifacts/*.ssp`` (committed, and checked against a fresh build of the sources
by ``tests/fmus/test_release_artifacts.py``) are copied into the wheel as ``cosim/artifacts/``, where
``cosim.common.paths`` finds them after ``$TRAS_COSIM_ARTIFACTS`` and ``./artifacts``. The sdist carries them too
(``MANIFEST.in``), so a wheel built from the sdist has them. An editable install reads the checkout's
``artifacts/`` in place and copies nothing. Everything else is in ``pyproject.toml``.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SOURCE = Path("artifacts")
PATTERNS = ("*.fmu", "*.ssp")
PACKAGED = Path("cosim", "artifacts")
"""Where the artifacts go inside the wheel, relative to its root (``cosim.common.paths.PACKAGED_ARTIFACTS``)."""


class BuildPyWithArtifacts(build_py):
    """``build_py`` that also copies the released FMUs and SSP into the built package."""

    def _artifacts(self) -> list[Path]:
        found = sorted(path for pattern in PATTERNS for path in SOURCE.glob(pattern))
        if not any(path.suffix == ".fmu" for path in found):
            raise SystemExit(f"{SOURCE.resolve()} holds no FMU: run 'tras-cosim build' before building a wheel")
        return found

    def run(self) -> None:
        super().run()
        if self.editable_mode:
            return
        target = Path(self.build_lib, PACKAGED)
        self.mkpath(str(target))
        for path in self._artifacts():
            self.copy_file(str(path), str(target / path.name))

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        outputs = super().get_outputs(include_bytecode)
        if self.editable_mode:
            return outputs
        return [*outputs, *(str(Path(self.build_lib, PACKAGED, path.name)) for path in self._artifacts())]


setup(cmdclass={"build_py": BuildPyWithArtifacts})
