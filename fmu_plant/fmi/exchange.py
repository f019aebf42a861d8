"""A step's inputs and outputs between the slave and the C front's shared buffer, compiled with the model cores.

:class:`~fmu_plant.fmi.slave_base.DeclaredSlave` stays a Python class (it derives from pythonfmu's), so its
``do_step`` runs in the interpreter; :class:`StepExchange` runs its loops over each input and output, and their
finiteness tests, in compiled code where the FMU's compiled cores load, and as plain Python elsewhere, with the
same result. The buffer's layout is documented once, in ``cosim/build/front/fmi_front.c`` ("the shared values");
:data:`HEADER` is its header's length.
"""

from __future__ import annotations

import math
from typing import Final

HEADER: Final = 5
"""Doubles before the inputs: inputs newer, outputs written, and the three stepper slots."""
NEWER_INPUTS: Final = 0
OUTPUTS_WRITTEN: Final = 1
STEP_FUNCTION: Final = 2
STEP_SLAVE: Final = 3
STEP_LOG_QUEUE: Final = 4


class StepExchange:
    """How one slave takes a step's inputs and gives its outputs: through the front's buffer of doubles once the
    slave has taken it (:attr:`view`), else through its attributes alone (pythonfmu's setReal and getReal).

    ``input_names`` are the Real inputs in value reference order, the order of their slots; ``output_order[k]``
    is the position, among the published values, of the output in slot k.
    """

    def __init__(self, input_names: tuple[str, ...]) -> None:
        self.input_names = input_names
        self.view: memoryview[float] | None = None
        self.outputs_offset = HEADER + len(input_names)
        self.output_order: tuple[int, ...] = ()

    def attach(self, view: memoryview[float], output_order: tuple[int, ...]) -> None:
        """Use ``view``, the buffer as doubles, from now on."""
        self.view = view
        self.output_order = output_order

    def take_inputs(self, attributes: dict[str, float]) -> bool:
        """Copy inputs newer than the slave's from the buffer into its ``attributes``; whether every input is
        finite now."""
        view = self.view
        names = self.input_names
        if view is not None and view[NEWER_INPUTS] != 0.0:
            for i in range(len(names)):
                attributes[names[i]] = view[HEADER + i]
            view[NEWER_INPUTS] = 0.0
        for i in range(len(names)):
            value: float = attributes[names[i]]
            if math.isinf(value) or math.isnan(value):
                return False
        return True

    def give_outputs(self, values: tuple[float, ...]) -> bool:
        """If every one of ``values`` (a step's outputs, in ``OUTPUTS`` order) is finite, write them into the
        buffer's output slots, flagged written, and return True; else False and nothing written."""
        for i in range(len(values)):
            value = values[i]
            if math.isinf(value) or math.isnan(value):
                return False
        view = self.view
        if view is not None:
            order = self.output_order
            offset = self.outputs_offset
            for k in range(len(order)):
                view[offset + k] = values[order[k]]
            view[OUTPUTS_WRITTEN] = 1.0
        return True
