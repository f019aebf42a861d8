"""One FMI 2.0 co-simulation FMU instantiated through fmpy, with its log captured.

The hot path (per communication step) uses fmpy's low-level ctypes functions on preallocated arrays:
see :class:`RealPort`. Everything else goes through fmpy's ordinary wrappers.
"""

from __future__ import annotations

import ctypes
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2True,
    fmi2ValueReference,
)

from .archive import check_archive
from .fmi_values import FmiValueError, fmi_value

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = range(5)


@dataclass(frozen=True)
class LogMessage:
    """One message from an FMU's logger callback."""

    status: int
    category: str
    text: str

    def __str__(self) -> str:
        return f"[{STATUS_NAMES[self.status]}] {self.text}"


class FmuCallError(RuntimeError):
    """An FMI call returned a status above Warning; the message names the FMU, the call and its log."""


_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


class FmuInstance:
    """An instantiated co-simulation FMU with name-based access and a captured log.

    ``name`` is the instance name used in messages. The FMU is extracted to a temporary folder that
    :meth:`close` removes.
    """

    def __init__(self, path: Path, name: str, logging_on: bool = True) -> None:
        self.path = Path(path)
        self.name = name
        check_archive(self.path)
        self.model_description = read_model_description(str(self.path))
        self.unzip_dir = extract(str(self.path))
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.messages: list[LogMessage] = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        self.fmu = FMU2Slave(
            guid=self.model_description.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.model_description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        try:
            self.fmu.instantiate(loggingOn=logging_on, callbacks=self._callbacks)
        except Exception:  # noqa: BLE001 - fmpy raises a bare Exception; the FMU's log says why
            shutil.rmtree(self.unzip_dir, ignore_errors=True)
            reason = self.last_problem() or 'no message logged'
            raise FmuCallError(f"{name}: fmi2Instantiate failed: {reason}") from None
        self.component = self.fmu.component
        self._do_step = self.fmu.dll.fmi2DoStep

    def _on_log(self, env: Any, instance: bytes, status: int, category: bytes, message: bytes) -> None:
        self.messages.append(LogMessage(int(status), (category or b"").decode(), (message or b"").decode()))

    # --- messages ---------------------------------------------------------------------------------------
    def problems(self, since: int = 0) -> list[LogMessage]:
        """Logged messages with a status of Warning or worse, from index ``since`` on."""
        return [m for m in self.messages[since:] if m.status >= FMI2_WARNING]

    def last_problem(self, since: int = 0) -> str:
        """The text of the last Error-or-worse message (or of any problem), '' when there is none."""
        found = [m for m in self.messages[since:] if m.status >= FMI2_ERROR] or self.problems(since)
        return found[-1].text if found else ""

    def check(self, status: int, call: str, time: float | None = None) -> None:
        """Raise :class:`FmuCallError` with a one-line reason if ``status`` is above Warning."""
        if status > FMI2_WARNING:
            when = "" if time is None else f" at t = {time:.6g} s"
            reason = self.last_problem() or "no message logged"
            raise FmuCallError(f"{self.name}: {call} returned {STATUS_NAMES[status]}{when}: {reason}")

    # --- lifecycle ----------------------------------------------------------------------------------------
    def initialize(self, start_time: float, stop_time: float | None, start_values: dict[str, Any]) -> None:
        """setupExperiment, start values, enterInitializationMode (exit is left to the caller)."""
        dll = self.fmu.dll  # the raw functions: fmpy's wrappers raise their own exception on an Error
        self.check(dll.fmi2SetupExperiment(self.component, 0, 0.0, start_time,
                                           int(stop_time is not None), stop_time or 0.0), "setupExperiment")
        self.set(start_values)
        self.check(dll.fmi2EnterInitializationMode(self.component), "enterInitializationMode")

    def exit_initialization(self) -> None:
        """exitInitializationMode; an Error message logged during it counts as a failure too."""
        since = len(self.messages)
        self.check(self.fmu.dll.fmi2ExitInitializationMode(self.component), "exitInitializationMode")
        errors = [m for m in self.messages[since:] if m.status >= FMI2_ERROR]
        if errors:
            raise FmuCallError(f"{self.name}: exitInitializationMode logged an error: {errors[-1].text}")

    def do_step(self, time: float, step: float) -> int:
        """fmi2DoStep through the raw ctypes function; returns the FMI status."""
        return self._do_step(self.component, time, step, fmi2True)

    def reset(self) -> None:
        """fmi2Reset: back to the state after instantiation."""
        self.check(self.fmu.dll.fmi2Reset(self.component), "reset")

    def close(self) -> None:
        """Terminate (if possible), free the instance and remove the extracted files."""
        try:
            self.fmu.fmi2Terminate(self.component)
        except Exception:  # noqa: BLE001 - an FMU that already failed may refuse to terminate
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.unzip_dir, ignore_errors=True)

    # --- values by name -------------------------------------------------------------------------------------
    def variable(self, name: str) -> Any:
        """The model description's variable ``name``; a KeyError names the FMU and the variable."""
        try:
            return self.variables[name]
        except KeyError:
            raise KeyError(f"{self.name} has no variable {name!r}") from None

    def set(self, values: dict[str, Any]) -> None:
        """Set values by name, each with the setter of its FMI type; a value of another type (``"4096"`` or
        ``40.5`` for an Integer, ``true`` for a Real) is an :class:`FmiValueError` naming the variable."""
        setters = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
                   "String": self.fmu.setString}
        for name, value in values.items():
            var = self.variable(name)
            try:
                typed = fmi_value(var, value)
            except FmiValueError as error:
                raise FmiValueError(f"{self.name}.{name}: {error}") from None
            setters[var.type]([var.valueReference], [typed])

    def get(self, names: list[str]) -> list[Any]:
        """Values by name, each with the getter of its FMI type."""
        getters = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Boolean": self.fmu.getBoolean,
                   "String": self.fmu.getString}
        return [getters[self.variable(n).type]([self.variable(n).valueReference])[0] for n in names]

    def parameter_values(self) -> dict[str, Any]:
        """Every parameter's present value, by name."""
        names = [v.name for v in self.model_description.modelVariables if v.causality == "parameter"]
        return dict(zip(names, self.get(names), strict=True))

    def real_port(self, names: list[str]) -> RealPort:
        """Preallocated ctypes access to the Real variables ``names``."""
        return RealPort(self, names)


class RealPort:
    """A fixed list of Real variables read or written in one raw ctypes call on preallocated arrays."""

    def __init__(self, instance: FmuInstance, names: list[str]) -> None:
        for name in names:
            if instance.variable(name).type != "Real":
                raise TypeError(f"{instance.name}.{name} is not a Real")
        self.instance = instance
        self.names = list(names)
        self.size = len(names)
        self.refs = (fmi2ValueReference * self.size)(*(instance.variable(n).valueReference for n in names))
        self.values = (fmi2Real * self.size)()
        self._get = instance.fmu.dll.fmi2GetReal
        self._set = instance.fmu.dll.fmi2SetReal

    def read(self) -> int:
        """fmi2GetReal into :attr:`values`; returns the FMI status."""
        return self._get(self.instance.component, self.refs, self.size, self.values)

    def write(self) -> int:
        """fmi2SetReal from :attr:`values`; returns the FMI status."""
        return self._set(self.instance.component, self.refs, self.size, self.values)
