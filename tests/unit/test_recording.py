"""The results CSV's number text: every double reads back bit for bit, whatever its magnitude or sign."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.run.recording import csv_rows


def _read_back(text: bytes, width: int) -> np.ndarray:
    rows = [[float(number) for number in line.split(b",")] for line in text.splitlines()]
    assert all(len(row) == width for row in rows)
    return np.array(rows, dtype=np.float64).reshape(-1, width)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def test_random_doubles_of_every_magnitude_read_back_bit_for_bit() -> None:
    rng = np.random.default_rng(2026)
    bits = rng.integers(0, 2**64, size=(2000, 25), dtype=np.uint64)
    block = bits.view(np.float64).copy()
    block[~np.isfinite(block)] = 1.5  # random bit patterns include NaNs and infinities: tested below
    assert _same_bits(_read_back(csv_rows(block), 25), block)


@pytest.mark.parametrize("value", [0.0, -0.0, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308, 0.1,
                                   0.001 * 60001, 60.001, 2.0, -1e-9, 1e16, 123456789012345678.0, np.pi])
def test_special_values_read_back_bit_for_bit(value: float) -> None:
    block = np.array([[value, -value, 0.5]])
    assert _same_bits(_read_back(csv_rows(block), 3), block)


def test_the_time_grid_reads_back_bit_for_bit_with_short_text() -> None:
    times = (np.arange(60001, dtype=float) * 0.001 + 0.0).reshape(-1, 1)
    text = csv_rows(times)
    assert _same_bits(_read_back(text, 1), times)
    assert text.splitlines()[1] == b"0.001" and text.splitlines()[-1] == b"60.0"


def test_a_block_with_nan_or_infinity_keeps_them_and_every_other_bit() -> None:
    block = np.array([[np.nan, 1.0 / 3.0], [np.inf, -np.inf], [-0.0, 1e-310]])
    text = csv_rows(block)
    assert text.splitlines()[:2] == [b"nan,0.33333333333333331", b"inf,-inf"]
    back = _read_back(text, 2)
    assert np.isnan(back[0, 0]) and _same_bits(back[1:], block[1:]) and back[0, 1] == block[0, 1]


def test_lines_are_whole_rows_and_an_empty_block_is_no_text() -> None:
    assert csv_rows(np.zeros((0, 4))) == b""
    assert csv_rows(np.array([[1.0, 2.0]])) == b"1.0,2.0\n"
    assert csv_rows(np.array([[1.0], [2.0]])) == b"1.0\n2.0\n"
