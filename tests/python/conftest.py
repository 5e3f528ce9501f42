"""Shared helpers of the Python module tests: where things are, and bitwise comparison."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

SOURCE_DIR = Path(os.environ.get("TWOMR_SOURCE_DIR", Path(__file__).resolve().parents[2]))
SCENARIOS = sorted((SOURCE_DIR / "scenarios").glob("*.json"))


def load_scenario(path):
    with open(path, encoding="utf-8") as handle:
        return json.load(handle)


def bits(values):
    """The IEEE bit patterns of float64 values: equal bits, not merely equal numbers (-0.0, NaN)."""
    array = np.ascontiguousarray(np.asarray(values, dtype=np.float64))
    return array.view(np.uint64)


def assert_same_bits(actual, expected, what):
    actual_bits, expected_bits = bits(actual), bits(expected)
    assert actual_bits.shape == expected_bits.shape, f"{what}: shape {actual_bits.shape} != {expected_bits.shape}"
    differ = np.flatnonzero(actual_bits.ravel() != expected_bits.ravel())
    assert differ.size == 0, (f"{what}: {differ.size} numbers differ, first at flat index {differ[0]}: "
                              f"{np.ravel(actual)[differ[0]]!r} != {np.ravel(expected)[differ[0]]!r}")


def assert_same_trajectory(actual, expected, what):
    """Two twomr.Trajectory objects, bit for bit."""
    assert actual.id == expected.id
    for field in ("t", "pose", "velocity", "wheel_speed", "odometry"):
        assert_same_bits(getattr(actual, field), getattr(expected, field), f"{what} {field}")


def assert_same_state(actual, expected, what):
    """Two state dicts, bit for bit."""
    assert actual.keys() == expected.keys(), what
    for key, value in expected.items():
        if key in ("id", "control", "saturated"):
            assert actual[key] == value, f"{what} {key}"
        elif key == "energy":
            assert actual[key].keys() == value.keys()
            for name in value:
                assert_same_bits(actual[key][name], value[name], f"{what} energy.{name}")
        else:
            assert_same_bits(actual[key], value, f"{what} {key}")


@pytest.fixture(scope="session")
def twomr_sim():
    path = os.environ.get("TWOMR_SIM")
    if not path:
        pytest.fail("TWOMR_SIM (the twomr-sim binary) is not set: run the tests through ctest")
    return path
