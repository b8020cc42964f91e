"""Point numba's kernel cache at the user's cache directory, before numba is imported.

``setfusion/__init__`` imports this module first. numba reads ``NUMBA_CACHE_DIR`` when it is
imported, so the variable is set here (only if the user has not set it) to
:func:`setfusion.caches.numba_cache_dir`; if numba was already imported by the caller, its live
configuration is updated as well (kernels are decorated, and their cache located, only when the
toolkit's modules are imported, which is after this).
"""

from __future__ import annotations

import os
import sys

from .caches import NUMBA_ENV_VAR, numba_cache_dir


def configure_numba_cache() -> str:
    """Set numba's cache directory (``$NUMBA_CACHE_DIR`` is honoured); return it."""
    directory = os.environ.get(NUMBA_ENV_VAR) or str(numba_cache_dir())
    os.environ[NUMBA_ENV_VAR] = directory
    config = sys.modules.get("numba.core.config")
    if config is not None:  # numba imported before us: its config was read already
        config.CACHE_DIR = directory  # type: ignore[attr-defined]
    return directory


configure_numba_cache()
