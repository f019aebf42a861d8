"""Resuming a campaign: ``campaign.json`` records what an output folder's rows were made from.

It holds the campaign's identity (every setting but ``runs`` and ``description``, with the base scenario
written out in full), its SHA-256, and the FMUs' digest. Running again on the same folder keeps the
finished rows only if all of these match; a different campaign is refused, naming the first key that
differs. Raising ``runs`` extends a campaign, since run ``i`` depends on the seed and ``i`` alone.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from ..common.errors import ConfigError
from .campaign import Campaign
from .errors import SweepError

MANIFEST_NAME = "campaign.json"


def first_difference(a: Any, b: Any, key: str = "") -> str | None:
    """The dotted key of the first place where two JSON-like values differ, ``None`` if they are equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        for name in sorted(set(a) | set(b)):
            found = first_difference(a.get(name), b.get(name), f"{key}.{name}" if key else name)
            if found is not None:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            found = first_difference(x, y, f"{key}[{i}]")
            if found is not None:
                return found
        return None
    return None if a == b else key


def check_manifest(out_dir: Path, campaign: Campaign, fmu_digest: str) -> None:
    """Write ``campaign.json`` into a new folder, or check that an existing one matches this campaign."""
    path = Path(out_dir) / MANIFEST_NAME
    identity = json.loads(json.dumps(campaign.identity))
    if path.is_file():
        stored = json.loads(path.read_text())
        key = first_difference(stored["campaign"], identity)
        if key is not None:
            raise ConfigError(f"{campaign.name}: key {key!r} differs from the campaign whose results are in "
                              f"{out_dir}; use another --out folder, or the campaign file as it was")
        if stored["fmus"] != fmu_digest:
            raise SweepError(f"{out_dir}: its results came from other FMUs (digest {stored['fmus'][:12]}, "
                             f"now {fmu_digest[:12]}); use another --out folder")
        return
    text = json.dumps(identity, sort_keys=True)
    manifest = {"campaign": identity, "sha256": hashlib.sha256(text.encode()).hexdigest(), "fmus": fmu_digest}
    path.write_text(json.dumps(manifest, indent=2) + "\n")
