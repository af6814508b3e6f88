"""Fixtures of the simulator's tests."""
import pytest

from .sim_systems import planar_block


@pytest.fixture(scope="session")
def block():
    return planar_block()
