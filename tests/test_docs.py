"""Every public function is documented (numpydoc) and names the paper's equations.

After python-control's ``control/tests/docstrings_test.py``: each argument
of each public callable appears in its docstring's Parameters section.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import linetrack_analysis

MODULES = sorted(
    m.name
    for m in pkgutil.iter_modules(linetrack_analysis.__path__, "linetrack_analysis.")
    if not m.name.rsplit(".", 1)[-1].startswith("_")
)


def _public(module):
    for name in getattr(module, "__all__", []):
        obj = getattr(module, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            yield name, obj


@pytest.mark.parametrize("modname", MODULES)
def test_module_has_all_and_docstring(modname):
    module = importlib.import_module(modname)
    assert module.__doc__ and len(module.__doc__) > 40, modname
    assert hasattr(module, "__all__"), modname
    for name in module.__all__:
        assert hasattr(module, name), f"{modname}.__all__ names missing {name}"


@pytest.mark.parametrize("modname", MODULES)
def test_every_argument_is_documented(modname):
    module = importlib.import_module(modname)
    for name, obj in _public(module):
        doc = inspect.getdoc(obj) or ""
        assert doc, f"{modname}.{name} has no docstring"
        if inspect.isclass(obj):
            continue
        params = [
            p
            for p in inspect.signature(obj).parameters.values()
            if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
        ]
        if params:
            assert "Parameters\n----------" in doc, f"{modname}.{name}: no Parameters section"
        for p in params:
            assert p.name in doc, f"{modname}.{name}: argument {p.name!r} not documented"


@pytest.mark.parametrize("modname", MODULES)
def test_functions_name_their_equations(modname):
    """A function says which equation(s) it implements, or its module says it implements none."""
    module = importlib.import_module(modname)
    if "no equation" in (module.__doc__ or ""):
        return
    for name, obj in _public(module):
        if not inspect.isfunction(obj):
            continue
        doc = inspect.getdoc(obj) or ""
        named = re.search(r"Eqs?\.\s*\(?\d+", doc) or "no equation" in doc
        assert named, f"{modname}.{name} does not name its equation(s)"
