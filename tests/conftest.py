"""Shared fixtures: engines and simulators are cheap (a compile is ~7 ms) but tests reuse them."""

from __future__ import annotations

import pytest

from v2gctl.resources import resolve_feeder


@pytest.fixture(scope="session")
def ieee34_master():
    return resolve_feeder("ieee34")


@pytest.fixture(scope="session")
def ieee34mod2_master():
    return resolve_feeder("ieee34mod2")
