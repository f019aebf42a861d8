"""The slave base's exchange of a step's values with the front's buffer and the cores' finiteness test, which
compiled code runs natively: the same answers as the Python they replace, and the buffer's layout kept."""

from __future__ import annotations

import math
import struct
import sys
from array import array

import numpy as np

from fmu_plant.fmi.exchange import FRONT_READS, HEADER, NEWER_INPUTS, OUTPUTS_WRITTEN, StepExchange
from fmu_plant.model.finite import finite

SPECIAL = [0.0, -0.0, 1.0, -1.0, sys.float_info.max, -sys.float_info.max, sys.float_info.min, 5e-324, -5e-324,
           math.inf, -math.inf, math.nan, -math.nan, float.fromhex("0x1.fffffffffffffp+1023")]


def test_finite_is_math_isfinite_for_every_kind_of_double() -> None:
    rng = np.random.default_rng(3)
    bits = rng.integers(0, 2**64, 20000, dtype=np.uint64)  # every exponent, NaN payloads and infinities included
    doubles = [struct.unpack("<d", struct.pack("<Q", int(b)))[0] for b in bits] + SPECIAL
    assert sum(not math.isfinite(x) for x in doubles) > 0  # the draw has non-finite ones
    assert [finite(x) for x in doubles] == [math.isfinite(x) for x in doubles]


def test_inputs_are_finite_exactly_when_math_says_so_with_or_without_a_buffer() -> None:
    for value in SPECIAL:
        exchange = StepExchange(("u_main", "u_tail"))
        assert exchange.take_inputs({"u_main": 0.5, "u_tail": value}) == math.isfinite(value)
        buffer = array("d", [0.0] * (HEADER + 2 + 1))
        exchange.attach(memoryview(buffer), (0,))
        buffer[NEWER_INPUTS], buffer[HEADER] = 1.0, value
        assert exchange.take_inputs({"u_main": 0.5, "u_tail": 0.0}) == math.isfinite(value)


def test_newer_inputs_are_taken_once_and_other_attributes_kept() -> None:
    exchange = StepExchange(("u_main", "u_tail"))
    buffer = array("d", [0.0] * (HEADER + 2 + 1))
    exchange.attach(memoryview(buffer), (0,))
    attributes: dict[str, object] = {"u_main": 0.0, "other": "kept", "u_tail": 1.0}
    buffer[HEADER:HEADER + 2] = array("d", [0.25, -0.5])
    assert exchange.take_inputs(attributes) and attributes == {"u_main": 0.0, "other": "kept", "u_tail": 1.0}
    buffer[NEWER_INPUTS] = 1.0
    assert exchange.take_inputs(attributes) and attributes == {"u_main": 0.25, "other": "kept", "u_tail": -0.5}
    assert buffer[NEWER_INPUTS] == 0.0
    attributes["u_main"] = 2.0  # set by pythonfmu's setReal: the buffer is not newer
    assert exchange.take_inputs(attributes) and attributes["u_main"] == 2.0


def test_outputs_go_to_their_slots_in_reference_order_unless_the_front_reads_them() -> None:
    exchange = StepExchange(())
    buffer = array("d", [0.0] * (HEADER + 3))
    exchange.attach(memoryview(buffer), (2, 0, 1))  # slot k holds published value order[k]
    assert exchange.give_outputs((10.0, 20.0, 30.0))
    assert buffer.tolist()[HEADER:] == [30.0, 10.0, 20.0] and buffer[OUTPUTS_WRITTEN] == 1.0
    buffer[OUTPUTS_WRITTEN] = FRONT_READS
    assert exchange.give_outputs((1.0, 2.0, 3.0))
    assert buffer.tolist()[HEADER:] == [30.0, 10.0, 20.0] and buffer[OUTPUTS_WRITTEN] == FRONT_READS
    buffer[OUTPUTS_WRITTEN] = 0.0
    for value in SPECIAL:
        assert exchange.give_outputs((1.0, value, 3.0)) == math.isfinite(value)
        assert (buffer[OUTPUTS_WRITTEN] == 1.0) == math.isfinite(value)
        buffer[OUTPUTS_WRITTEN] = 0.0
    assert StepExchange(()).give_outputs((math.nan,)) is False and StepExchange(()).give_outputs((0.0,))
