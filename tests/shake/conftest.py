"""Fixtures of the ground-truth tests."""

from __future__ import annotations

import pytest

from softgrasp.sim import configure_threads


@pytest.fixture(scope="session", autouse=True)
def cli_threads():
    """The thread counts the CLI uses (one ipctk and one MKL thread): reproducible numbers."""
    configure_threads()
