"""Shared fixtures and Hypothesis strategies for the test suite."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest
from hypothesis import settings
from hypothesis import strategies as st

#: The repository (the bootstrap lives outside the installed package, in tools/).
ROOT = Path(__file__).resolve().parent.parent


def _load_bootstrap():
    name = "linetrack_bootstrap"
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / "environment.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


#: ``tools/environment.py``, the repository's standard-library bootstrap.
bootstrap = _load_bootstrap()

settings.register_profile("default", max_examples=60, deadline=None, derandomize=True)
settings.load_profile("default")

#: Heading inside the model's domain, away from the singular +-pi/2.
headings = st.floats(min_value=-1.45, max_value=1.45, allow_nan=False)
#: Real coordinates of moderate size.
reals = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False)
#: Strictly positive parameters (f, h, gains), log-uniform-ish.
positives = st.floats(min_value=-2.0, max_value=2.0).map(lambda e: 10.0**e)


def pytest_collection_modifyitems(config, items):
    """The slow tier's files first: under ``pytest -n auto --dist loadfile`` (``make test``) the
    longest file starts at once instead of last, on one core while the other takes the rest."""
    slow = {item.path for item in items if item.get_closest_marker("notebook")}
    items.sort(key=lambda item: item.path not in slow)  # stable: each file keeps its order


@pytest.fixture(scope="session")
def report():
    """The full verification, computed once."""
    from linetrack_analysis.paper.verification import verify

    return verify()


def close(a: float, b: float, tol: float = 1e-9) -> bool:
    """Relative-or-absolute closeness for numeric identity checks."""
    return math.isclose(a, b, rel_tol=tol, abs_tol=tol)
