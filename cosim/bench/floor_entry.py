"""Entry script of a benchmark floor FMU: the FMU's own entry script, then its slave class over a trivial core.

``cosim/bench/floor.py`` puts this file in place of the FMU's entry script, keeps the original as
``floor_real_entry.py`` and writes the slave class's name into ``floor.json``. Everything of the FMU is its
own (the C front, the shared values, the slave base's checks in every doStep, the private import) except the
core: it holds the outputs at zero and its step does nothing, so what is left is the cost of the FMI front and
the slave base alone. pythonfmu runs this script with locals of their own: what the functions use comes
from ``self``.
"""

import json
import sys
from pathlib import Path

_resources = Path(sys.path[0]) if Path(sys.path[0], "private_import.py").is_file() else Path(__file__).parent
_real = _resources / "floor_real_entry.py"
exec(compile(_real.read_text(), str(_real), "exec"), globals(), locals())  # noqa: S102 - the FMU's own script
_name = json.loads((_resources / "floor.json").read_text())["slave"]


class _TrivialCore:
    """The outputs, held at zero; nothing to step, nothing to save."""

    def __init__(self, outputs: tuple[str, ...]) -> None:
        for output in outputs:
            setattr(self, output, 0.0)

    def snapshot(self) -> dict:
        return {}

    def restore(self, state: dict) -> None:
        pass


def _build_core(self) -> list:
    self.core = self.TrivialCore(self.OUTPUTS)
    return []


def _step(self, current_time: float, step_size: float) -> None:
    pass


_floors = globals().setdefault("_floor_classes", {})
_full = globals()[_name]
if _full not in _floors:
    _floors[_full] = type(_full)(_name, (_full,), {"build_core": _build_core, "step": _step,
                                                   "TrivialCore": _TrivialCore, "__module__": globals()["__name__"],
                                                   "__qualname__": _name})
globals()[_name] = _floors[_full]
locals()[_name] = _floors[_full]
