"""Zip archives that are byte-identical for identical content: sorted entries, fixed dates and modes."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable
from pathlib import Path

ZIP_DATE = (1980, 1, 1, 0, 0, 0)
"""The time stamp of every entry (the earliest a zip can hold)."""


def reproducible_zip(files: dict[str, bytes], executable: Callable[[str], bool] = lambda name: False) -> bytes:
    """A deflated zip of ``files`` (name to content): sorted, dated ZIP_DATE, rw-r--r-- or rwxr-xr-x."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if executable(name) else 0o644) << 16
            archive.writestr(info, files[name])
    return buffer.getvalue()


def read_zip(path: Path) -> dict[str, bytes]:
    """Every file entry of a zip archive, name to content."""
    with zipfile.ZipFile(path) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist() if not info.is_dir()}
