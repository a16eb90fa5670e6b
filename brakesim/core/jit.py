"""The ``jit`` decorator of every compiled law, and numba's on-disk cache kept honest.

``@jit`` is ``numba.njit(cache=True, nogil=True)``: compiled on first call, cached on disk
for the next process; ``@jit(inline=True)`` also asks numba to inline it into its callers.
With ``NUMBA_DISABLE_JIT=1`` in the environment the same functions run as plain Python.

numba's on-disk cache knows a compiled function by its own source file only.

A compiled function that calls compiled code of another module embeds that code, and its
cache entry stays valid when only the other module changed (an edited source tree, an
install over an older one with the same file of the caller). :func:`drop_if_changed`,
called when a module is imported (before any of its functions is first called), removes
that module's cache entries when a file they depend on differs from the last time.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba import njit


def jit(fn=None, *, inline: bool = False):
    """``numba.njit(cache=True, nogil=True)``, optionally ``inline="always"``."""
    decorate = njit(cache=True, nogil=True, **({"inline": "always"} if inline else {}))
    return decorate if fn is None else decorate(fn)


def drop_if_changed(module_file: str, depends_on: tuple[str, ...]) -> None:
    """Remove the numba cache entries of ``module_file`` if ``depends_on`` changed.

    The dependencies' contents are hashed into ``__pycache__/<module>.deps``; entries in
    ``NUMBA_CACHE_DIR`` are dropped too. An unwritable package folder is left alone.
    """
    here = Path(module_file)
    cache = here.parent / "__pycache__"
    package = Path(__file__).resolve().parents[1]  # brakesim/
    digest = hashlib.sha256()
    for name in depends_on:  # relative to the module's folder, or "brakesim/..." paths
        path = package.parent / name if name.startswith("brakesim/") else here.parent / name
        digest.update(path.read_bytes())
    stamp = cache / f"{here.stem}.deps"
    try:
        if stamp.read_text() == digest.hexdigest():
            return
    except OSError:
        pass
    try:
        for entry in cache.glob(f"{here.stem}.*.nb[ic]"):
            entry.unlink(missing_ok=True)
        for entry in _elsewhere(here.stem):
            entry.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:
        pass


def _elsewhere(stem: str) -> list[Path]:
    """Cache entries of ``stem`` in numba's own cache folder (``NUMBA_CACHE_DIR``, where
    numba writes when the package folder is read-only)."""
    import os

    root = os.environ.get("NUMBA_CACHE_DIR")
    if not root or not Path(root).is_dir():
        return []
    return [p for p in Path(root).rglob(f"{stem}.*.nb[ic]") if "brakesim" in str(p)]
