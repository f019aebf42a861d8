"""A trivial pythonfmu slave for the benchmark floor: the interface of a real FMU, and no work.

The benchmark copies this script under a module name per FMU and puts ``interface.json`` (input and
output names) into the FMU's resources.
"""

import json
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class BenchFloor(Fmi2Slave):
    """Copies nothing, computes nothing: each doStep returns at once."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        interface = json.loads(Path(self.resources, "interface.json").read_text())
        self.modelName = interface["model_name"]
        for name in interface["inputs"]:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous), nested=False)
        for name in interface["outputs"]:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                        variability=Fmi2Variability.continuous), nested=False)

    def do_step(self, current_time, step_size):
        return True
