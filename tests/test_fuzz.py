"""Property-based fuzzing of the three input files through the CLI's ``main``, in-process.

Hypothesis builds TOML documents for each file kind (scenario, grid, robustness config): the
known keys with values of every type (extreme floats, huge integers, strings, lists, nested
tables), unknown keys, and raw bytes. With small size limits, every document must end in exit
status 0 or 2, never an exception; nothing is written on 2; nothing written on 0 holds a NaN or
an infinity.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from linetrack_analysis import cli
from linetrack_analysis import defaults as D
from linetrack_analysis.numeric.scenario import SCHEMA
from linetrack_analysis.numeric.sweep import GRID_SCHEMA
from linetrack_analysis.robustness.config import CONFIG_KEYS

pytestmark = pytest.mark.fuzz

TRIED = {"scenario": 0, "grid": 0, "config": 0}
OUTCOMES = {"scenario": {}, "grid": {}, "config": {}}

floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-308, 5e-324, 1e308, -1e308, 0.5, 1.0, 3.0, 1e-300]),
    st.floats(min_value=1e-3, max_value=10.0),
)
ints = st.one_of(st.integers(min_value=-(2**63), max_value=2**63 - 1), st.integers(-3, 50))
scalars = st.one_of(floats, ints, st.booleans(), st.text(max_size=8))
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=8,
)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


def _toml(doc: dict) -> str:
    top = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    tables = []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append(f"[{json.dumps(k)}]")
            tables += [f"{json.dumps(kk)} = {_toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(top + tables) + "\n"


def _tables(schema: dict[str, dict]) -> st.SearchStrategy:
    """Documents with known tables and keys (random values), sometimes an unknown one."""
    known = {
        t: st.dictionaries(st.sampled_from(sorted(keys)), values, max_size=4)
        for t, keys in schema.items()
    }
    return st.fixed_dictionaries({}, optional=known).flatmap(
        lambda d: st.one_of(
            st.just(d),
            st.dictionaries(st.text(max_size=6), values, max_size=2).map(
                lambda extra: {**d, **extra}
            ),
        )
    )


scenario_docs = _tables({k: v for k, v in SCHEMA.items() if k})
grid_axes = st.fixed_dictionaries(
    {
        a: st.one_of(
            st.just({"values": [1.0]}),
            st.fixed_dictionaries({"values": st.lists(floats, min_size=0, max_size=3)}),
            st.fixed_dictionaries({"min": floats, "max": floats, "count": ints}),
        )
        for a in ("K1", "K2", "K3", "s")
    }
)
grid_docs = st.tuples(
    grid_axes, _tables({k: v for k, v in GRID_SCHEMA.items() if k not in ("K1", "K2", "K3", "s")})
).map(lambda pair: {**pair[0], **pair[1]})
config_docs = st.dictionaries(st.sampled_from(sorted(CONFIG_KEYS)), values, max_size=4)


def _documents(kind_docs):
    return st.one_of(
        kind_docs.map(lambda d: _toml(d).encode("utf-8")),
        st.binary(max_size=64),
        kind_docs.map(lambda d: _toml(d).encode("utf-8") + b"\xff\x00"),
    )


def _small_limits(monkeypatch):
    monkeypatch.setitem(D.defaults, "sweep.max_memory_mb", 1.0)
    monkeypatch.setitem(D.defaults, "sweep.memory_ceiling_mb", 1.0)  # a file cannot raise it
    monkeypatch.setitem(D.defaults, "sweep.validate", 1)
    monkeypatch.setitem(D.defaults, "robustness.max_frames", 40)
    monkeypatch.setitem(D.defaults, "robustness.max_runs", 20)
    monkeypatch.setitem(D.defaults, "robustness.max_draws", 5000)
    monkeypatch.setitem(D.defaults, "robustness.max_memory_mb", 100.0)


_BAD_NUMBER = re.compile(r"\b(nan|inf|infinity)\b", re.IGNORECASE)


def _run(kind: str, command: list[str], flag: str, data: bytes, capsys):
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "input.toml", Path(tmp) / "out"
        src.write_bytes(data)
        if kind == "config":  # a one-second run, so that a valid config fits the small limits
            short = Path(tmp) / "short.toml"
            short.write_text("[simulation]\nhorizon = 1.0\n")
            command = [*command, "--scenario", str(short)]
        status = cli.main([*command, flag, str(src), "--out", str(out)])
        capsys.readouterr()
        TRIED[kind] += 1
        OUTCOMES[kind][status] = OUTCOMES[kind].get(status, 0) + 1
        assert status in (0, 2), (status, data[:300])
        if status == 2:
            assert not out.exists(), data[:300]
            return
        for path in out.iterdir():
            if path.suffix == ".json":
                json.loads(
                    path.read_text(),
                    parse_constant=lambda c, p=path: pytest.fail(f"{c} in {p.name}"),
                )
            elif path.suffix == ".csv":
                assert not _BAD_NUMBER.search(path.read_text()), path.name


#: Examples per file kind; ``LINETRACK_FUZZ_EXAMPLES=1000 pytest -m fuzz`` looks harder.
EXAMPLES = int(os.environ.get("LINETRACK_FUZZ_EXAMPLES", "60"))
_FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.function_scoped_fixture,
        HealthCheck.filter_too_much,
    ],
)


@_FUZZ
@given(data=_documents(scenario_docs))
def test_fuzz_scenario_files(monkeypatch, capsys, data):
    _small_limits(monkeypatch)
    _run("scenario", ["simulate"], "--scenario", data, capsys)


@_FUZZ
@given(data=_documents(grid_docs))
def test_fuzz_grid_files(monkeypatch, capsys, data):
    _small_limits(monkeypatch)
    _run("grid", ["sweep"], "--grid", data, capsys)


@settings(_FUZZ, max_examples=max(1, EXAMPLES * 2 // 3))
@given(data=_documents(config_docs))
def test_fuzz_robustness_config_files(monkeypatch, capsys, data):
    _small_limits(monkeypatch)
    _run("config", ["robustness"], "--config", data, capsys)


def test_fuzz_report():
    """Print how many documents each fuzz test tried and how they ended (for the record)."""
    print(f"fuzz: documents tried {TRIED}, exit statuses {OUTCOMES}")
