"""The results table ``results.csv``: one row per finished run, appended and synced to disk as it comes.

Columns: ``index``, ``status`` (ok or failed), ``reason``, the campaign's drawn values, the metrics of
:mod:`cosim.metrics` (rad, PWM units, s), one ``claim_*`` column per paper claim, ``meets_claims`` and the
run's wall time ``seconds``. Floats are written with ``repr``, so they read back as the same doubles; a
failed run leaves its metric and claim cells empty. A row cut short by a crash is dropped on reopening.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any

from ..metrics import PAPER_CLAIMS
from .errors import SweepError

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: no advisory lock
    fcntl = None

TABLE_NAME = "results.csv"
METRIC_COLUMNS = ("steady_max_phi", "steady_max_psi", "transient_max_phi", "transient_max_psi", "rms_phi",
                  "rms_psi", "effort_rms_u_main", "effort_rms_u_tail", "effort_mean_du_main",
                  "effort_mean_du_tail", "steady_seconds")
CLAIM_COLUMNS = tuple(f"claim_{claim.metric}" for claim in PAPER_CLAIMS)


def table_columns(parameter_columns: list[str]) -> list[str]:
    """The header of a campaign with these drawn-value columns."""
    return ["index", "status", "reason", *parameter_columns, *METRIC_COLUMNS, *CLAIM_COLUMNS, "meets_claims",
            "seconds"]


def format_cell(value: Any) -> str:
    """A cell's text: ``repr`` for floats, ``true``/``false`` for booleans, empty for a missing value."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value)) if isinstance(value, float) else str(value)


def parse_cell(text: str) -> float | bool | None:
    """A numeric or boolean cell back as a value (``None`` when empty)."""
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    return float(text)


def read_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """The header and the complete rows of a table (a torn last line is left out)."""
    text = Path(path).read_text() if Path(path).is_file() else ""
    text = text[: text.rfind("\n") + 1]
    reader = csv.DictReader(io.StringIO(text))
    rows = list(reader)
    return list(reader.fieldnames or []), rows


class ResultsTable:
    """The open table of one output folder; only one process may hold it."""

    def __init__(self, path: Path, columns: list[str]) -> None:
        self.path = Path(path)
        self.columns = columns
        self.stream = open(self.path, "a+", newline="")
        if fcntl is not None:
            try:
                fcntl.flock(self.stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                self.stream.close()
                raise SweepError(f"{self.path}: another sweep is writing to this folder") from None
        self.stream.seek(0)
        text = self.stream.read()
        if text and not text.endswith("\n"):
            self.stream.truncate(text.rfind("\n") + 1)
        found, self.rows = read_rows(self.path)
        if found and found != columns:
            self.stream.close()
            raise SweepError(f"{self.path}: its columns are not this campaign's; use another --out folder")
        self.writer = csv.DictWriter(self.stream, columns, extrasaction="ignore", lineterminator="\n")
        if not found:
            self.writer.writeheader()
            self._sync()

    def finished(self) -> set[int]:
        """Indices of the runs that have a row."""
        return {int(row["index"]) for row in self.rows}

    def append(self, row: dict[str, Any]) -> None:
        """Write one run's row and sync it to disk."""
        self.writer.writerow({name: format_cell(row.get(name)) for name in self.columns})
        self._sync()

    def _sync(self) -> None:
        self.stream.flush()
        os.fsync(self.stream.fileno())

    def close(self) -> None:
        self.stream.close()

    def __enter__(self) -> ResultsTable:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
