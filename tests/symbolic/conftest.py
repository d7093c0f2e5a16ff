"""Shared fixtures of the symbolic tests: seeded random strict-feedback plants."""
from __future__ import annotations

import pytest

# pytest's default "prepend" import mode puts this directory on sys.path
from random_plants import random_plant, random_reference


@pytest.fixture
def make_plant():
    """Factory ``make_plant(n, seed, gains=True)`` of seeded random plants (`random_plants`)."""
    return random_plant


@pytest.fixture
def make_reference():
    """Factory ``make_reference(seed)`` of smooth references."""
    return random_reference
