"""Recording a run: every output at every communication point, kept in memory and written to ``results.csv``.

The master's getReal calls write each step's outputs straight into the next row of a block of
:data:`BLOCK_ROWS` rows (:meth:`Recorder.views` gives the ctypes arrays over the block's memory), so nothing
is copied or formatted per step. When a block is full, :meth:`Recorder.flush` fills in its time column, copies
it into the kept data and writes it to the CSV in one formatting call and one write.

The CSV follows the FMI cross-check layout: ``"time"`` first, quoted names, one row per communication point,
each number the shortest decimal text that reads back as the same double (:func:`csv_rows`). The file only
ever holds whole rows: a write that fails (a full disk, say) is cut back to the last whole row and raises
:class:`OutputError`, naming the file.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np
import orjson

BLOCK_ROWS = 1000
"""Rows per block: what is lost at most if the process is killed, and how often Ctrl-C is looked at."""
NON_FINITE_FORMAT = "%.17g"
"""For a block holding NaN or an infinity (JSON has no text for them): 17 significant digits, which also read back
as the same double, and ``nan``, ``inf``, ``-inf``."""


def csv_rows(block: np.ndarray) -> bytes:
    """The CSV lines of a 2-D block of doubles, each number the shortest text that reads back bit for bit.

    orjson's numpy serialiser writes shortest round-trip decimals (``0.001``, ``-8.4e-9``, ``-0.0``) in C, about
    ten times faster than Python's ``%`` formatting; its nested-list text becomes CSV by two byte replacements.
    """
    block = np.ascontiguousarray(block, dtype=np.float64)
    if block.shape[0] == 0:
        return b""
    if not np.isfinite(block).all():
        row = ",".join([NON_FINITE_FORMAT] * block.shape[1])
        return ("\n".join([row] * block.shape[0]) % tuple(block.ravel().tolist()) + "\n").encode()
    text = orjson.dumps(block, option=orjson.OPT_SERIALIZE_NUMPY)  # b"[[a,b],[c,d]]"
    return text[2:-2].replace(b"],[", b"\n") + b"\n"


class OutputError(Exception):
    """A results file or folder that cannot be written; ``str()`` is one line naming the path and why."""


def output_error(path: Path, error: OSError, what: str = "cannot write") -> OutputError:
    """The one-line :class:`OutputError` for ``error`` on ``path``."""
    return OutputError(f"{path}: {what}: {error.strerror or error}")


class CsvFile:
    """``results.csv`` written with unbuffered writes, so that the file only ever ends with a whole row."""

    def __init__(self, path: Path, columns: list[str]) -> None:
        self.path = path
        try:
            self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        except OSError as error:
            raise output_error(path, error) from None
        self.size = 0
        """Bytes on disk: the header and whole rows."""
        self.rows = 0
        self.write((",".join(f'"{c}"' for c in columns) + "\n").encode())
        self.rows = 0
        """Rows on disk, the header not counted."""

    def write(self, data: bytes, lines: int | None = None) -> None:
        """Append ``data`` (whole lines; ``lines`` of them, counted here if not given); on failure keep its whole
        lines that reached the disk, then raise."""
        done = 0
        try:
            while done < len(data):
                done += os.write(self.fd, memoryview(data)[done:])
        except OSError as error:
            whole = data.rfind(b"\n", 0, done) + 1  # the lines of this text that reached the disk whole
            self.size += whole
            self.rows += data.count(b"\n", 0, whole)
            try:
                os.ftruncate(self.fd, self.size)
            except OSError:
                pass  # nothing more can be done; the error below says what happened
            raise output_error(self.path, error) from None
        self.size += len(data)
        self.rows += data.count(b"\n") if lines is None else lines

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


class Recorder:
    """The rows of one run: a block that getReal writes into, the rows kept (``keep``), and the CSV.

    Row ``j`` is communication point ``start + j * step`` (row 0: after initialisation); the time column is
    computed, not recorded.
    """

    def __init__(self, columns: list[str], steps: int, start_time: float, step_size: float,
                 csv_path: Path | None = None, keep: bool = True) -> None:
        self.width = len(columns)
        self.start_time, self.step_size = start_time, step_size
        self.block = np.zeros((BLOCK_ROWS, self.width))
        self.data = np.empty((steps + 1, self.width)) if keep else None
        self.rows = 0
        """Rows flushed so far."""
        self.csv = CsvFile(csv_path, columns) if csv_path is not None else None

    def views(self, column: int, size: int) -> list[ctypes.Array]:
        """For each row of the block, a ctypes array of ``size`` doubles over its columns from ``column`` on."""
        row_type = ctypes.c_double * size
        return [row_type.from_buffer(self.block, 8 * (row * self.width + column)) for row in range(BLOCK_ROWS)]

    def block_memory(self) -> ctypes.Array:
        """The whole block as one ctypes array of doubles, row after row (what the C stepping kernel writes)."""
        return (ctypes.c_double * self.block.size).from_buffer(self.block)

    def flush(self, count: int) -> None:
        """The block's first ``count`` rows are whole: keep them and write them to the CSV."""
        if count <= 0:
            return
        block = self.block[:count]
        first = self.rows
        block[:, 0] = np.arange(first, first + count, dtype=float) * self.step_size + self.start_time
        if self.data is not None:
            self.data[first:first + count] = block
        self.rows += count
        if self.csv is not None:
            try:
                self.csv.write(csv_rows(block), count)
            finally:
                self.rows = self.csv.rows  # after a failed write: the rows on disk, all of them whole

    def kept(self) -> np.ndarray | None:
        """The rows kept so far (``keep``), or None."""
        return None if self.data is None else self.data[: self.rows]

    def close(self) -> None:
        if self.csv is not None:
            self.csv.close()
