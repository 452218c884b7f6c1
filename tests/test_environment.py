"""The environment declaration: schema validation and the bootstrap's errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, bootstrap

EnvironmentError_ = bootstrap.EnvironmentError_
load_environment = bootstrap.load_environment

GOOD = (ROOT / "environment.toml").read_text()


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "environment.toml"
    p.write_text(text)
    return p


def test_repository_declaration_is_valid():
    env = load_environment()
    assert env.python_version == f"{sys.version_info[0]}.{sys.version_info[1]}"
    assert env.lock.exists()
    assert "texlive-xetex" in env.debian_packages


def test_lock_pins_every_dependency_exactly():
    env = load_environment()
    lines = [ln.split(";")[0].strip() for ln in env.lock.read_text().splitlines()]
    pins = [ln for ln in lines if ln and not ln.startswith("#")]
    assert pins and all("==" in ln for ln in pins)
    names = {ln.split("==")[0].lower() for ln in pins}
    assert {
        "sympy",
        "casadi",
        "control",
        "numpy",
        "scipy",
        "matplotlib",
        "pytest",
        "hypothesis",
    } <= names


def _pins(path: Path) -> dict[str, str]:
    out = {}
    for ln in path.read_text().splitlines():
        ln = ln.strip()
        if ln and not ln.startswith("#") and "==" in ln:
            name, rest = ln.split("==", 1)
            out.setdefault(name.strip().lower(), []).append(rest.strip())
    return out


def test_the_bench_venv_holds_the_peers_with_the_same_shared_pins():
    env = load_environment()
    assert env.bench is not None and env.bench.venv != env.venv
    assert {"gfortran", "g++"} <= set(env.bench.debian)
    bench, main_ = _pins(env.bench.lock), _pins(env.lock)
    assert {"numbalsoda", "jax", "diffrax"} <= set(bench)
    assert not {"numbalsoda", "jax", "diffrax"} & set(main_)  # not runtime dependencies
    shared = set(bench) & set(main_)
    assert {"numpy", "numba", "scipy", "casadi"} <= shared
    assert all(bench[name] == main_[name] for name in shared)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("[python]", "[python]\nversoin = '3.11'"), "python.versoin"),
        (lambda t: t.replace('version = "3.11"', "version = 3.11"), "python.version"),
        (lambda t: t.replace('version = "3.11"', 'version = "three"'), "python.version"),
        (lambda t: t.replace("schema = 1", "schema = 2"), "schema"),
        (lambda t: t + "\n[extra]\nx = 1\n", "[extra]"),
        (lambda t: t.replace('kernel = "linetrack-analysis"\n', ""), "jupyter.kernel"),
        (
            lambda t: t.replace('packages = ["texlive-xetex"', 'packages = [1, "texlive-xetex"'),
            "debian.packages",
        ),
        (lambda t: t.replace('venv = ".venv-bench"', 'venvv = ".venv-bench"'), "bench.venvv"),
        (
            lambda t: t.replace('debian = ["gfortran", "g++"]', 'debian = "gfortran"'),
            "bench.debian",
        ),
    ],
)
def test_bad_declarations_name_the_key(tmp_path, edit, message):
    bad = edit(GOOD)
    assert bad != GOOD
    with pytest.raises(EnvironmentError_, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_environment(_write(tmp_path, bad))


def test_bootstrap_usage_error_exits_2():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "environment.py"), "nonsense"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and "usage" in proc.stderr
