"""Parameter records of every output folder: `run.json` and a short hash.

Cached stages (DEM, fields, streamlines) put `params_hash(their parameters)`
in their output paths, so a change upstream makes a new folder and a change
downstream re-uses the old one.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path


def canonical_json(params: dict) -> str:
    return json.dumps(params, sort_keys=True, separators=(",", ":"), default=float)


def params_hash(params: dict, length: int = 8) -> str:
    """Short, stable hash of a parameter dict (key order does not matter)."""
    return hashlib.sha256(canonical_json(params).encode()).hexdigest()[:length]


def write_run_json(folder: str | Path, params: dict) -> Path:
    path = Path(folder) / "run.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(params, sort_keys=True, indent=2, default=float) + "\n")
    return path
