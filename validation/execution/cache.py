"""The grid-point cache: one JSON record per point, content-addressed, written atomically.

Each grid point's result is one JSON file in ``cache_dir/<study>/`` named by
:func:`point_key`: a hash of the study name, the point's parameters and a fingerprint of the
code and the design (:func:`code_fingerprint`, to which a caller appends the design's own
fingerprint).  Files are written atomically (:func:`atomic_write_json`: temporary file in the
same directory, then :func:`os.replace`), so an interrupted run leaves only whole records; a
rerun loads them (:func:`read_record`) and computes only the missing points, and a code or
design change starts afresh (old files stay, unused).  A record is
``{"_schema": SCHEMA_VERSION, "params": point, **result}``; one that is unreadable, of another
shape or of another schema version is named in a :class:`CacheWarning` and recomputed.

Nothing in a key depends on where this code lives: the key hashes the study name, the point's
parameters and the fingerprint, and the fingerprint hashes the source text of
:data:`FINGERPRINT_PACKAGES` (paths relative to the repository root), not module names.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from vp_model.results import to_jsonable

__all__ = [
    "SCHEMA_VERSION",
    "CacheWarning",
    "FINGERPRINT_PACKAGES",
    "default_cache_dir",
    "code_fingerprint",
    "point_key",
    "atomic_write_json",
    "read_record",
]

#: Version of a cached point's record layout (``{"_schema", "params", ...}``); a record of
#: another version, of another shape, or unreadable is named in a warning and recomputed.
SCHEMA_VERSION = 1


class CacheWarning(UserWarning):
    """A cache entry was damaged or of the wrong shape and is recomputed."""


def default_cache_dir() -> Path:
    """The grid-point cache shared by ``vpfea validate`` and ``vpfea select``:
    ``$VPFEA_CACHE/validation`` if the variable is set, else ``~/.cache/vpfea/validation``."""
    base = os.environ.get("VPFEA_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "vpfea")
    return Path(base) / "validation"


#: Packages (and files) whose source text keys the cache: the models, the model adapter and
#: the cases.  The studies' aggregation code is not part of the key (editing a table does not
#: recompute the grid); a study that changes what a point computes changes its point
#: parameters (which key its cache entries).
FINGERPRINT_PACKAGES = ("vp_model", "fea_reference", "meshes", "validation/registry.py", "validation/cases.py")


def code_fingerprint(root: str | Path | None = None, packages: Iterable[str] = FINGERPRINT_PACKAGES) -> str:
    """sha256 (16 hex) over the ``*.py`` files of the model packages and the studies."""
    root = Path(root) if root else Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for pkg in packages:
        base = root / pkg
        files = [base] if base.is_file() else sorted(base.rglob("*.py"))
        for f in files:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def point_key(study: str, params: dict, fingerprint: str) -> str:
    blob = json.dumps({"study": study, "params": to_jsonable(params), "fp": fingerprint}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def atomic_write_json(path: Path, data: Any) -> None:
    """Write ``data`` (made JSON-serialisable) to ``path`` whole or not at all: a temporary
    file in the same directory, fsync'ed, then :func:`os.replace`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(to_jsonable(data), fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_record(path: Path, params: dict) -> dict | None:
    """A cached record, or None (with a :class:`CacheWarning` naming the file) if it is
    unreadable, not a record of this point, or of another schema version."""
    try:
        with open(path, encoding="utf-8") as fh:
            rec = json.load(fh)
    except (OSError, ValueError) as exc:  # ValueError: bad JSON, bad bytes
        why = f"unreadable ({type(exc).__name__})"
    else:
        if not isinstance(rec, dict):
            why = f"a JSON {type(rec).__name__}, not a record"
        elif rec.get("_schema") != SCHEMA_VERSION:
            why = f"schema {rec.get('_schema')!r}, expected {SCHEMA_VERSION}"
        elif rec.get("params") != to_jsonable(params):
            why = "a record of another grid point"
        else:
            return rec
    warnings.warn(f"cache entry {path} is {why}; recomputing it", CacheWarning, stacklevel=3)
    return None
