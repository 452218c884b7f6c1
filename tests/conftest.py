"""Shared fixtures and Hypothesis strategies for the test suite."""

from __future__ import annotations

import math

import pytest
from hypothesis import settings
from hypothesis import strategies as st

settings.register_profile("default", max_examples=60, deadline=None, derandomize=True)
settings.load_profile("default")

#: Heading inside the model's domain, away from the singular +-pi/2.
headings = st.floats(min_value=-1.45, max_value=1.45, allow_nan=False)
#: Real coordinates of moderate size.
reals = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False)
#: Strictly positive parameters (f, h, gains), log-uniform-ish.
positives = st.floats(min_value=-2.0, max_value=2.0).map(lambda e: 10.0**e)


@pytest.fixture(scope="session")
def report():
    """The full verification, computed once."""
    from linetrack_analysis.verification import verify

    return verify()


def close(a: float, b: float, tol: float = 1e-9) -> bool:
    """Relative-or-absolute closeness for numeric identity checks."""
    return math.isclose(a, b, rel_tol=tol, abs_tol=tol)
