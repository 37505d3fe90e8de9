"""Shared paths: the repository's shipped recordings."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RECORDINGS = ROOT / "recordings"


@pytest.fixture
def rig():
    return RECORDINGS / "rig.toml"


@pytest.fixture
def positive():
    return RECORDINGS / "belt_positive.lvm"
