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


#: The ways :func:`damage_entry` spoils a cache entry.
DAMAGES = ("flip_payload", "truncate", "empty", "other_magic", "other_key", "not_a_pickle")


def damage_entry(data: bytes, damage: str, magic: bytes) -> bytes:
    """A cache entry (``magic``, 64-hex key, newline, 64-hex SHA-256, newline, payload) spoilt
    one way of :data:`DAMAGES`: the derivations' and the kernels' caches share the format."""
    import hashlib

    head = len(magic) + 65
    if damage == "flip_payload":
        i = head + 65 + (len(data) - head - 65) // 2
        return data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1 :]
    if damage == "truncate":
        return data[: len(data) // 2]
    if damage == "empty":
        return b""
    if damage == "other_magic":
        return magic.replace(b"-1\n", b"-0\n") + data[len(magic) :]
    if damage == "other_key":
        return magic + b"0" * 64 + data[len(magic) + 64 :]
    assert damage == "not_a_pickle"  # a right header and checksum over bytes that do not load
    body = b"not a pickle"
    key = data[len(magic) : len(magic) + 64]
    return magic + key + b"\n" + hashlib.sha256(body).hexdigest().encode() + b"\n" + body


@pytest.fixture(scope="session")
def report():
    """The full verification, computed once."""
    from linetrack_analysis.paper.verification import verify

    return verify()


def close(a: float, b: float, tol: float = 1e-9) -> bool:
    """Relative-or-absolute closeness for numeric identity checks."""
    return math.isclose(a, b, rel_tol=tol, abs_tol=tol)
