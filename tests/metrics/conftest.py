"""Fixtures for the metric tests (builders live in ``_metric_cases.py``)."""

from __future__ import annotations

import pytest


@pytest.fixture(params=[0, 1, 2])
def seed(request) -> int:
    """Seeds for the randomised property tests."""
    return request.param
