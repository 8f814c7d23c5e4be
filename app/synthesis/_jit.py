"""numba, imported once its cache folder is chosen (numba reads it on import).

Numba caches the compiled kernels beside their modules. Where that folder is not
writable (an installed package served by another user) and no ``NUMBA_CACHE_DIR`` is
set, a private folder in the temp dir is used: the kernels then compile once per
machine and user, not once per process (numba's own fallback, ``~/.cache``, is often
not writable for a service user either). Modules with compiled kernels import numba
from here.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _numba_cache_dir() -> None:
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    here = Path(__file__).resolve().parent
    pycache = here / "__pycache__"
    if os.access(pycache if pycache.exists() else here, os.W_OK):
        return
    uid = os.getuid() if hasattr(os, "getuid") else 0
    os.environ["NUMBA_CACHE_DIR"] = str(Path(tempfile.gettempdir()) / f"ecoroute-numba-{uid}")


_numba_cache_dir()

import numba  # noqa: E402

__all__ = ["numba"]
