"""Stale compiled kernels: numba's on-disk cache (``njit(cache=True)``) is invalidated when the kernel's own source
file changes, not when a jitted function it calls from another module does. A kernel of st_planner that calls
merge_world.courtesy or merge_world.prediction would then keep running the old code after an update of merge_world
alone. ``drop_stale`` keeps a digest of those modules' sources beside each kernel's cache and empties the cache
when it differs, so the next call compiles against the code that is installed.
"""
from __future__ import annotations

import hashlib
import inspect
from pathlib import Path


def sources_digest(*modules) -> str:
    h = hashlib.sha256()
    for m in modules:
        h.update(inspect.getsource(m).encode())
    return h.hexdigest()


def drop_stale(kernels, *dependencies) -> None:
    """Empty the on-disk cache of each of ``kernels`` (numba dispatchers with cache=True) compiled against other
    sources of the ``dependencies`` (modules) than the installed ones."""
    digest = sources_digest(*dependencies)
    for k in kernels:
        cache = getattr(k, "_cache", None)
        path = getattr(cache, "_cache_path", None)
        if path is None:   # not a cached dispatcher (or another numba): nothing on disk to go stale
            continue
        stamp = Path(path) / f"{k.__qualname__}.{k.__module__.rsplit('.', 1)[-1]}.deps"
        try:
            if stamp.is_file() and stamp.read_text() == digest:
                continue
            cache.flush()
            stamp.parent.mkdir(parents=True, exist_ok=True)
            stamp.write_text(digest)
        except OSError:    # a read-only cache: numba recompiles in memory when it cannot save either
            continue
