"""Shared paths of the binding's tests: the core crate's independent test vectors."""

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[2] / "magbeads-core" / "tests" / "data"
MU0_OVER_4PI = 1e-7


def read_csv(name):
    """The columns of a test-vector CSV file as a dict of arrays."""
    rows = np.loadtxt(DATA / name, delimiter=",", skiprows=1, ndmin=2)
    header = (DATA / name).read_text().splitlines()[0].split(",")
    return {h: rows[:, k] for k, h in enumerate(header)}


@pytest.fixture
def data():
    return read_csv
