"""What the master's stepping loop needs of one component, prepared once per run.

Everything here is fixed for the whole run: the raw ctypes calls of the FMU, its value references and the
ctypes arrays they read and write. The loops copy the fields they use into local tuples before stepping, so
a step reads no attribute.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ComponentPlan:
    """One component's part of a step: set its connected and signal inputs, doStep, get its outputs."""

    position: int
    """The component's index in the system's order."""
    component: Any
    """The FMU instance's fmi2Component pointer."""
    input_values: Any | None
    """The ctypes array of its input values (None without inputs); the loop and the signals write it."""
    feeds: list[tuple[int, int, int]]
    """(input index, position of the source component, index among its outputs) per connection."""
    set_real: Callable[..., int]
    input_refs: Any | None
    input_count: int | None
    do_step: Callable[..., int]
    get_real: Callable[..., int]
    output_refs: Any
    output_count: int
    views: Sequence[Any]
    """The recording block's rows of this component's outputs, one ctypes array per row."""
