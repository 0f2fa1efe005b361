"""What a command leaves beside its output: the settings it was asked for, what it computed,
and the files it read with their SHA-256 (``plan.csv`` -> ``plan.summary.json``).

``carene report`` reads these instead of computing again with defaults; the schema name
``carene.artefact`` marks them.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

__all__ = ["SCHEMA", "artefact_path", "artefact_text", "read_artefact", "json_default"]

SCHEMA = "carene.artefact"


def artefact_path(out) -> Path:
    """Where the artefact of output ``out`` lies: ``plan.csv`` -> ``plan.summary.json``."""
    out = Path(out)
    return out.with_name(out.stem + ".summary.json")


def json_default(x):
    """numpy scalars and arrays as plain JSON values (``json.dumps(..., default=)``)."""
    import numpy as np

    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x)}")


def finite_json(x):
    """``x`` with every NaN or infinite number made ``None`` (JSON's null), numpy's values
    made plain: ``json.dumps`` writes them as ``NaN``, which no strict JSON parser reads
    (a rehearsal's held-out error of a full factorial)."""
    import math

    import numpy as np

    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: finite_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite_json(v) for v in x]
    if isinstance(x, (np.generic, np.ndarray)):
        return finite_json(x.tolist() if isinstance(x, np.ndarray) else x.item())
    return x


def artefact_text(command: str, inputs: dict, body: dict) -> str:
    """The artefact's JSON: the command, the files it read (role -> path; None skipped), what
    it computed."""
    import carene

    files = {}
    for role, p in inputs.items():
        if p is None:
            continue
        p = Path(p)
        files[role] = {"file": str(p), "name": p.name,
                       "sha256": hashlib.sha256(p.read_bytes()).hexdigest()}
    return json.dumps(finite_json({"schema": SCHEMA, "command": command,
                                   "carene_version": carene.__version__, "inputs": files,
                                   **body}), indent=1, default=json_default, allow_nan=False)


def read_artefact(out) -> dict | None:
    """The artefact beside output ``out``, or None when there is none (or it is unreadable)."""
    p = artefact_path(out)
    if not p.exists():
        return None
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) and d.get("schema") == SCHEMA else None
