"""The analyses' results kept between runs, keyed by everything they depend on.

`dscarver accessibility`, `setups` and `carve` run one after another on one part each start a
fresh document, and so did the whole analysis again (the 1.83M-face bunny: 688 s for the three,
348 s for `carve` alone). An Accessibility or Setups object's result is a pure function of its
core call: the part's mesh as meshed (vertices after its placement, faces, name), the cutter, the
settings, the code and the libraries. So the result file is kept under the digest of those, and
a recompute whose digest is kept reads the file instead of computing (`ResultFeature.execute`);
a Setups object's digest takes its Accessibility's digest in place of the analysis itself.

- Where: $DSCARVER_CACHE, else $XDG_CACHE_HOME/dscarver/results, else ~/.cache/dscarver/results.
  DSCARVER_CACHE=off (or 0, none) turns it off.
- Size: at most $DSCARVER_CACHE_MB megabytes (default 2048); the least recently used files go
  first.
- A file is written whole (a temporary file renamed into place) or not at all; one that cannot
  be read is removed and the result computed. Where nothing can be written (a read-only home, a
  full disk) the results are computed as before: the cache only ever saves time.
- The code's digest covers every source file of the workbench's core and the versions of the
  libraries it runs on, so a changed algorithm never reads an old result.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from functools import lru_cache

from ..environment import ADDON_ROOT, REQUIRED

DEFAULT_MB = 2048
OFF = {"off", "0", "none", "no", "false"}


def folder() -> str | None:
    """The cache's folder, or None when it is turned off."""
    chosen = os.environ.get("DSCARVER_CACHE")
    if chosen is not None:
        return None if chosen.strip().lower() in OFF else chosen
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "dscarver", "results")


def limit_bytes() -> int:
    try:
        return int(float(os.environ.get("DSCARVER_CACHE_MB", DEFAULT_MB)) * 2 ** 20)
    except ValueError:
        return DEFAULT_MB * 2 ** 20


@lru_cache(maxsize=1)
def code_digest() -> str:
    """The core's sources and the libraries' versions."""
    from importlib import metadata

    digest = hashlib.blake2b(digest_size=20)
    core = os.path.join(ADDON_ROOT, "dscarver_wb", "core")
    for root, dirs, files in os.walk(core):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(f for f in files if f.endswith(".py")):
            path = os.path.join(root, name)
            digest.update(os.path.relpath(path, core).encode())
            with open(path, "rb") as source:
                digest.update(source.read())
    for package in sorted(REQUIRED.values()):
        try:
            version = metadata.version(package)
        except metadata.PackageNotFoundError:
            version = "?"
        digest.update(f"{package}={version};".encode())
    return digest.hexdigest()


def digest(*parts) -> str:
    """The key of a core call: the code's digest and the pickled `parts` (function name,
    arguments, settings: plain data and arrays, pickled the same way every run)."""
    h = hashlib.blake2b(digest_size=20)
    h.update(code_digest().encode())
    h.update(pickle.dumps(parts, protocol=5))
    return h.hexdigest()


def _path(key: str) -> str | None:
    where = folder()
    return None if where is None else os.path.join(where, f"{key}.npz")


def find(key: str) -> str | None:
    """The kept result file for `key`, marked as just used; None when there is none."""
    path = _path(key) if key else None
    if path is None or not os.path.isfile(path):
        return None
    try:
        os.utime(path)
    except OSError:
        pass
    return path


def forget(key: str) -> None:
    path = _path(key)
    if path is not None:
        try:
            os.remove(path)
        except OSError:
            pass


def keep(key: str, data: bytes) -> bool:
    """Keep `data` under `key` (whole or not at all), then trim the cache to its limit; False
    when it could not be written."""
    path = _path(key) if key else None
    if path is None or not data or len(data) > limit_bytes():
        return False
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix=".partial-", dir=os.path.dirname(path))
        try:
            with os.fdopen(handle, "wb") as out:
                out.write(data)
            os.replace(temporary, path)
        except BaseException:
            os.remove(temporary)
            raise
    except OSError:
        return False
    trim(os.path.dirname(path), limit_bytes())
    return True


def trim(where: str, limit: int) -> None:
    """Remove the least recently used files until the rest fit in `limit` bytes."""
    try:
        entries = []
        for entry in os.scandir(where):
            if entry.is_file() and entry.name.endswith(".npz"):
                stat = entry.stat()
                entries.append((stat.st_mtime, stat.st_size, entry.path))
    except OSError:
        return
    total = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries):
        if total <= limit:
            break
        try:
            os.remove(path)
            total -= size
        except OSError:
            pass
