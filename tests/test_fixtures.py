"""The runtime's torques against the committed fixture (`tests/fixtures/regenerate.py`): a
stepped session of every built-in and shipped scene under a scripted hand writes, tick for
tick, the torques it wrote when the fixture was made. Bit for bit: the refactors since kept the
arithmetic. A change that alters the torques on purpose regenerates the fixture and says why."""

from __future__ import annotations

import importlib.util
import pathlib

import numpy as np
import pytest

FIXTURES = pathlib.Path(__file__).parent / "fixtures"
_spec = importlib.util.spec_from_file_location("regenerate", FIXTURES / "regenerate.py")
regenerate = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(regenerate)
EXPECTED = np.load(FIXTURES / "torques.npz")


@pytest.mark.parametrize("name", sorted(regenerate.CASES))
def test_torques_match_the_fixture(name):
    want = EXPECTED[name]
    got = regenerate.torques(regenerate.CASES[name])
    assert got.shape == want.shape
    assert np.abs(want).max() > 0.1, "the case drives the motors"
    diff = np.abs(got - want).max()
    assert np.array_equal(got, want), f"{name}: torques differ from the fixture by up to {diff:.3g} N·m"


def test_every_case_is_in_the_fixture():
    assert set(EXPECTED.files) == set(regenerate.CASES)
