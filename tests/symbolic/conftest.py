"""Shared fixtures of the symbolic-model tests."""

from __future__ import annotations

import pytest

import fodesign


@pytest.fixture(scope="session")
def paper():
    return fodesign.load_scenario("paper")
