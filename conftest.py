"""Shared test configuration of tests and notebooks.

Headless plotting, a deterministic Hypothesis profile and a per-session field cache (the suite
never reads or writes the user's ``~/.cache/setfusion``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

from planning.cache import CACHE_ENV_VAR  # noqa: E402

settings.register_profile(
    "toolkit",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "toolkit"))


_CACHE_DIR: tempfile.TemporaryDirectory[str] | None = None


def pytest_configure(config: pytest.Config) -> None:
    """Point ``$SETFUSION_CACHE`` at a fresh per-session directory, before any test runs.

    ``planning.cache.default_cache_dir`` reads the variable at call time, and subprocesses (the
    CLI tests) and notebook kernels (nbmake) inherit ``os.environ``, so every default-cache use
    in the session lands here. (An autouse fixture would not reach nbmake's notebook items.)
    """
    global _CACHE_DIR
    _CACHE_DIR = tempfile.TemporaryDirectory(prefix="setfusion-cache-")
    os.environ[CACHE_ENV_VAR] = _CACHE_DIR.name


def pytest_unconfigure(config: pytest.Config) -> None:
    """Remove the session's field cache."""
    if _CACHE_DIR is not None:
        os.environ.pop(CACHE_ENV_VAR, None)
        _CACHE_DIR.cleanup()


@pytest.fixture(scope="session")
def hermetic_field_cache() -> Path:
    """The per-session field cache directory set by :func:`pytest_configure`."""
    return Path(os.environ[CACHE_ENV_VAR])
