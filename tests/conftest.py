"""Shared test configuration: headless plotting, a deterministic Hypothesis profile and a
per-session field cache (the suite never reads or writes the user's ``~/.cache/setfusion``)."""

from __future__ import annotations

import os
from collections.abc import Iterator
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


@pytest.fixture(scope="session", autouse=True)
def hermetic_field_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Point ``$SETFUSION_CACHE`` at a fresh per-session directory.

    ``planning.cache.default_cache_dir`` reads the variable at call time, and subprocesses
    (the CLI tests) inherit ``os.environ``, so every default-cache use in the suite lands here.
    """
    directory = tmp_path_factory.mktemp("setfusion-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(CACHE_ENV_VAR, str(directory))
        yield directory
