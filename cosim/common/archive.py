"""Zip archives: byte-identical ones for identical content (sorted entries, fixed dates and modes), and the
one reader that every FMU and SSP passes through before any tool unpacks it.

:func:`open_archive` refuses an archive with an entry that could land outside its extraction folder: an
absolute name, a ``..`` component, or a symbolic link. FMUs inside an archive (an SSP's
``resources/*.fmu``) are checked the same way, since the tools unpack them in turn.
"""

from __future__ import annotations

import io
import re
import stat
import zipfile
from collections.abc import Callable
from pathlib import Path

from .errors import ConfigError

ZIP_DATE = (1980, 1, 1, 0, 0, 0)
"""The time stamp of every entry (the earliest a zip can hold)."""
NESTED_ARCHIVES = (".fmu",)
"""Entries that are archives a tool unpacks too."""


class UnsafeArchiveError(ConfigError):
    """An archive that is not a zip, or has an entry that could write outside its folder: one line."""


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


def unsafe_reason(info: zipfile.ZipInfo) -> str | None:
    """Why unpacking this entry could write outside the extraction folder, or None if it cannot."""
    name = info.filename
    if name.startswith(("/", "\\")) or re.match(r"[A-Za-z]:", name):
        return "an absolute name"
    if ".." in re.split(r"[/\\]", name):
        return "a name with a '..' component"
    if stat.S_ISLNK(info.external_attr >> 16):
        return "a symbolic link"
    return None


def _check(archive: zipfile.ZipFile, label: str) -> None:
    for info in archive.infolist():
        reason = unsafe_reason(info)
        if reason is not None:
            raise UnsafeArchiveError(f"{label}: entry {info.filename!r} is {reason}, which could write outside "
                                     "the extraction folder: archive refused")
        if info.filename.lower().endswith(NESTED_ARCHIVES) and not info.is_dir():
            with _open(io.BytesIO(archive.read(info)), f"{label}: {info.filename}") as inner:
                _check(inner, f"{label}: {info.filename}")


def _open(source: Path | io.BytesIO, label: str) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(source)
    except (OSError, zipfile.BadZipFile) as error:
        raise UnsafeArchiveError(f"{label}: not a readable zip archive ({error})") from None


def open_archive(path: Path) -> zipfile.ZipFile:
    """The zip archive at ``path``, open for reading, once every entry (and nested FMU) is checked."""
    archive = _open(Path(path), str(path))
    try:
        _check(archive, str(path))
    except BaseException:
        archive.close()
        raise
    return archive


def check_archive(path: Path) -> None:
    """Refuse (:class:`UnsafeArchiveError`) an archive that :func:`open_archive` would refuse."""
    open_archive(path).close()


def read_zip(path: Path) -> dict[str, bytes]:
    """Every file entry of a checked zip archive, name to content."""
    with open_archive(path) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist() if not info.is_dir()}
