"""The slave base's loop over the inputs and the cores' finiteness test, which compiled code runs natively: the
same answers as the Python they replace."""

from __future__ import annotations

import math
import struct
import sys

import numpy as np

from fmu_plant.finite import finite
from fmu_plant.fmi.exchange import store

SPECIAL = [0.0, -0.0, 1.0, -1.0, sys.float_info.max, -sys.float_info.max, sys.float_info.min, 5e-324, -5e-324,
           math.inf, -math.inf, math.nan, -math.nan, float.fromhex("0x1.fffffffffffffp+1023")]


def test_finite_is_math_isfinite_for_every_kind_of_double() -> None:
    rng = np.random.default_rng(3)
    bits = rng.integers(0, 2**64, 20000, dtype=np.uint64)  # every exponent, NaN payloads and infinities included
    doubles = [struct.unpack("<d", struct.pack("<Q", int(b)))[0] for b in bits] + SPECIAL
    assert sum(not math.isfinite(x) for x in doubles) > 0  # the draw has non-finite ones
    assert [finite(x) for x in doubles] == [math.isfinite(x) for x in doubles]


def test_store_sets_each_name_to_its_value_and_leaves_the_rest() -> None:
    attributes: dict[str, object] = {"u_main": 0.0, "other": "kept", "u_tail": 1.0}
    store(attributes, ("u_main", "u_tail", "tau"), (0.25, -0.5, 1e-3))
    assert attributes == {"u_main": 0.25, "other": "kept", "u_tail": -0.5, "tau": 1e-3}
