"""Fixtures for the whole suite."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

# The same generated examples on every run and machine (a fresh CI clone has no example
# database): a property test that fails, fails reproducibly; HYPOTHESIS_PROFILE=explore
# searches new examples.
settings.register_profile("suite", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "suite"))


@pytest.fixture(scope="session", autouse=True)
def private_object_cache(tmp_path_factory):
    """Point ``SOFTGRASP_CACHE`` at a fresh folder, so tests never touch the user's mesh cache."""
    folder = tmp_path_factory.mktemp("softgrasp-cache")
    previous = os.environ.get("SOFTGRASP_CACHE")
    os.environ["SOFTGRASP_CACHE"] = str(folder)
    yield folder
    if previous is None:
        os.environ.pop("SOFTGRASP_CACHE", None)
    else:
        os.environ["SOFTGRASP_CACHE"] = previous
