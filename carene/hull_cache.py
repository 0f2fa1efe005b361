"""A cache of hull tables (issue 20): a command that sails a hull file a second time builds
its table from the stored splines instead of tabulating the hull again (0.2-0.3 s).

An entry is keyed by the SHA-256 of what the table is made of: the hull file's bytes (none
for the boat's own Delft hull), the table's arguments (the Delft hull's geometry and
the displacement, the sea, the grids' settings, the mismatch rule) and carene's own source
(:func:`carene.sim.rehearsal._code_digest`'s: a table tabulated by other code is not
reused).
It holds the splines' knots and coefficients and the table's box (JSON, no pickle), so the
table built from it is the same function, to the bit, as the one tabulated.

The entries live in one folder: ``$CARENE_CACHE_DIR``, else the platform's user cache folder
(``$XDG_CACHE_HOME/carene`` or ``~/.cache/carene``; ``~/Library/Caches/carene`` on macOS;
``%LOCALAPPDATA%\\carene\\Cache`` on Windows). Each is written atomically
(:func:`carene.outputs.write_atomic`: a temporary file in the folder, then renamed), so a
failed write leaves nothing behind; an entry that cannot be read (corrupt, truncated, of
another format) is ignored and written again. A cache that cannot be written (a read-only
folder, a file where the folder should be) costs the table's time, never the command; why
is kept (:func:`unusable`) for the command to say in one note.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import os
import sys
from pathlib import Path

import numpy as np

__all__ = ["cache_dir", "table_key", "load_table", "store_table", "cached_table", "FORMAT",
           "unusable"]

#: The entries' format: an entry of another is ignored (and rebuilt).
FORMAT = "carene-hull-table-1"
#: The entries kept (4-5 MB each): storing one more removes the least recently used.
MAX_ENTRIES = 16


#: Why this process could not write the cache (None: it could, or has not tried).
_unusable: str | None = None


def unusable(clear: bool = False) -> str | None:
    """Why the cache could not be written in this process (its folder and the system's
    reason), or None: a command says it in one note (the library does not print);
    ``clear``: forgotten once said."""
    global _unusable
    why = _unusable
    if clear:
        _unusable = None
    return why


def cache_dir() -> Path:
    """The folder of the cache (see the module notes)."""
    env = os.environ.get("CARENE_CACHE_DIR")
    if env:
        return Path(env)
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
        return Path(base) / "carene" / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "carene"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "carene"


def table_key(hull_bytes: bytes | None, arguments) -> str:
    """The entry's name: SHA-256 of the hull file's bytes, ``repr(arguments)`` (what else
    the table depends on, reproducible: numbers, strings, frozen dataclasses), carene's
    source digest, the Delft coefficients' and numpy's version (its LAPACK makes the
    splines' coefficients: another numpy may round them otherwise)."""
    import numpy as np

    h = hashlib.sha256(FORMAT.encode())
    for part in (hull_bytes or b"", repr(arguments).encode(), _source_digest().encode(),
                 _regressions_digest().encode(), np.__version__.encode()):
        h.update(hashlib.sha256(part).digest())
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def _source_digest() -> str:
    """:func:`carene.sim.rehearsal._code_digest` (the same digest, ``tests/test_hull_cache.py``)
    without importing the subpackages to find their folders (carene.doe's import is 0.03 s
    the race does not otherwise pay)."""
    from importlib.util import find_spec

    h = hashlib.sha256()
    for name in ("carene", "carene.doe", "carene.fits", "carene.sim"):
        root = Path(find_spec(name).origin).resolve().parent
        for f in sorted(root.glob("*.py")):
            h.update(f"{name}/{f.name}".encode())
            h.update(f.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def _regressions_digest() -> str:
    """A digest of the tables of coefficients the Delft hull reads (package data, not
    source: :func:`carene.sim.rehearsal._code_digest` does not see them)."""
    import carene.data

    h = hashlib.sha256()
    for f in sorted(Path(carene.data.__file__).resolve().parent.glob("*coefficients*.csv")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def _path(key: str) -> Path:
    if len(key) != 64 or any(c not in "0123456789abcdef" for c in key):
        raise ValueError(f"not a cache key: {key!r}")      # a key never names a path
    return cache_dir() / f"hull-table-{key}.npz"


# The box's values keep their types (numpy float64, tuples) through JSON.
def _encode(v):
    if isinstance(v, np.float64):
        return {"f64": float(v)}
    if isinstance(v, tuple):
        return {"tuple": [_encode(x) for x in v]}
    if isinstance(v, list):
        return [_encode(x) for x in v]
    if isinstance(v, dict):
        return {"dict": [[k, _encode(x)] for k, x in v.items()]}
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    raise TypeError(f"cannot store {type(v).__name__} in a hull table's box")


def _decode(v):
    if isinstance(v, list):
        return [_decode(x) for x in v]
    if isinstance(v, dict):
        (tag, x), = v.items()
        return {"f64": np.float64, "tuple": lambda y: tuple(_decode(z) for z in y),
                "dict": lambda y: {k: _decode(z) for k, z in y}}[tag](x)
    return v


def store_table(key: str, table) -> bool:
    """Store ``table`` (a :class:`~carene.sim.vpp.HullTable` with its splines) under ``key``;
    False where the cache cannot be written."""
    from carene.inputs import InputError
    from carene.outputs import write_atomic

    if not table.splines:
        return False
    try:
        box = json.dumps(_encode(table.box))
    except TypeError:        # a box holding what JSON cannot keep exactly: not cached
        return False
    # the entry holds its own key: one copied or renamed under another's name is not used
    arrays = {"format": np.array(FORMAT), "key": np.array(key), "name": np.array(table.name),
              "box": np.array(box)}
    for part, (knots, flat) in table.splines.items():
        arrays[f"{part}_flat"] = np.asarray(flat, float)
        for i, k in enumerate(knots):
            arrays[f"{part}_knots{i}"] = np.asarray(k, float)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    global _unusable
    try:
        write_atomic(_path(key), buf.getvalue(), force=True)
    except InputError as e:
        folder, why = cache_dir(), e.message.removeprefix("cannot be written: ")
        for p in (folder, *folder.parents):     # the nearest that exists: a file in the way?
            if p.exists():
                why = why if p.is_dir() else \
                    "a file, not a folder" if p == folder else f"{p} is a file, not a folder"
                break
        _unusable = f"{folder}: {why}"
        return False
    _prune()
    return True


def _prune(keep: int = MAX_ENTRIES) -> None:
    """Remove the least recently used entries beyond ``keep`` (this cache's own files only)."""
    import time

    try:
        entries = sorted(cache_dir().glob("hull-table-*.npz"), key=lambda f: f.stat().st_mtime)
        for f in entries[:max(len(entries) - keep, 0)]:
            f.unlink(missing_ok=True)
        # a writer killed before its rename leaves its temporary file: gone after a day
        for f in cache_dir().glob(".hull-table-*.tmp"):
            if time.time() - f.stat().st_mtime > 86400:
                f.unlink(missing_ok=True)
    except OSError:
        pass


def load_table(key: str):
    """The table stored under ``key``, or None (no entry, or one that cannot be read)."""
    from carene.sim.vpp import table_from_splines

    path = _path(key)
    try:
        data = path.read_bytes()
    except OSError:
        return None
    try:
        os.utime(path)          # used: the last to be pruned
    except OSError:             # a read-only or shared cache is read all the same
        pass
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            if str(z["format"]) != FORMAT or "key" not in z.files or str(z["key"]) != key:
                return None
            splines = {}
            for part in ("main", "trim"):
                if f"{part}_flat" not in z:
                    continue
                knots = []
                while f"{part}_knots{len(knots)}" in z:
                    knots.append(z[f"{part}_knots{len(knots)}"].tolist())
                splines[part] = (knots, z[f"{part}_flat"])
            box = _decode(json.loads(str(z["box"])))
            name = str(z["name"])
        if "main" not in splines or len(splines["main"][0]) != 4:
            return None
        return table_from_splines(name, splines, box)
    except Exception:      # a corrupt entry of any kind: ignored, tabulated and stored again
        return None


def cached_table(hull_bytes: bytes | None, arguments, tabulate):
    """The table of ``arguments`` (and the hull file's bytes) from the cache, else
    ``tabulate()``'s, stored for the next time. Returns ``(table, hit)``."""
    key = table_key(hull_bytes, arguments)
    table = load_table(key)
    if table is not None:
        return table, True
    table = tabulate()
    store_table(key, table)
    return table, False
