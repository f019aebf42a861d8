"""Whether a float is finite, in a form that compiled cores test without a Python call.

mypyc compiles ``math.isinf`` and ``math.isnan`` to C, but ``math.isfinite`` stays a call into the math module with
a boxed float; :func:`finite` gives the same answer as ``math.isfinite`` for every double.
"""

from __future__ import annotations

import math


def finite(x: float) -> bool:
    """``math.isfinite(x)``: neither infinite nor NaN."""
    return not (math.isinf(x) or math.isnan(x))
