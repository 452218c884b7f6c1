"""The dependency tiers: each subpackage imports only from the ones before it, and the symbolic
tier runs with the heavy libraries absent."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "linetrack_analysis"
#: Each tier and what it may import from the package (besides itself).
ALLOWED = {
    "symbolic": set(),
    "paper": {"symbolic"},
    "numeric": {"symbolic", "defaults", "records", "files", "inputs", "limits", "keys"},
    "robustness": {
        "symbolic",
        "numeric",
        "defaults",
        "records",
        "files",
        "inputs",
        "limits",
        "keys",
    },
    "direction": {
        "symbolic",
        "numeric",
        "defaults",
        "records",
        "files",
        "inputs",
        "limits",
        "keys",
    },
    "endpoint": {"symbolic", "numeric", "defaults", "records", "files", "inputs", "limits", "keys"},
    "robot": {
        "symbolic",
        "numeric",
        "robustness",
        "defaults",
        "records",
        "files",
        "inputs",
        "limits",
        "keys",
    },
    # the bridges to Corke's toolboxes: any controller of the toolkit as an RTB driver
    "toolboxes": {
        "symbolic",
        "numeric",
        "robustness",
        "direction",
        "endpoint",
        "robot",
        "defaults",
        "records",
        "files",
        "inputs",
        "limits",
        "keys",
    },
    # a user's law through the whole machinery (``linetrack analyze``)
    "analyze": {
        "symbolic",
        "numeric",
        "robustness",
        "direction",
        "endpoint",
        "defaults",
        "records",
        "files",
        "inputs",
        "limits",
        "keys",
    },
    "publish": {
        "analyze",
        "symbolic",
        "paper",
        "numeric",
        "robustness",
        "direction",
        "endpoint",
        "defaults",
        "records",
        "files",
        "inputs",
        "keys",
    },
    # the command line's commands: anything of the package but the parser made from them
    "commands": {
        "analyze",
        "symbolic",
        "paper",
        "numeric",
        "robustness",
        "direction",
        "endpoint",
        "robot",
        "toolboxes",
        "publish",
        "defaults",
        "records",
        "files",
        "inputs",
        "limits",
    },
}
TOP_LEVEL = {"defaults", "records", "files", "inputs", "limits", "keys"}  # standard library only


def _package_imports(source: str, tier: str | None) -> set[str]:
    """The first component below ``linetrack_analysis`` of every import in a module's source."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            if node.level == 0:
                parts = (node.module or "").split(".")
                if parts[0] == "linetrack_analysis" and len(parts) > 1:
                    found.add(parts[1])
            elif node.level == 1 and tier is None and node.module:
                found.add(node.module.split(".")[0])
            elif node.level == 2:
                found.add((node.module or "").split(".")[0] or "<package>")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "linetrack_analysis" and len(parts) > 1:
                    found.add(parts[1])
    return found


@pytest.mark.parametrize("tier", sorted(ALLOWED))
def test_each_tier_imports_only_from_the_tiers_before_it(tier):
    for path in sorted((PACKAGE / tier).glob("*.py")):
        used = _package_imports(path.read_text(encoding="utf-8"), tier) - {tier}
        assert used <= ALLOWED[tier], f"{path.name} imports {sorted(used - ALLOWED[tier])}"


def test_the_shared_top_level_modules_use_the_standard_library_only():
    """Each imports the standard library and the other top-level modules only (``keys`` reads
    the controller registry by name, lazily, when a table of gains is first asked for)."""
    for name in TOP_LEVEL:
        tree = ast.parse((PACKAGE / f"{name}.py").read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                mods = (
                    [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]
                )
                sibling = isinstance(node, ast.ImportFrom) and node.level == 1
                for mod in mods:
                    root = (mod or "").split(".")[0]
                    assert (
                        root in sys.stdlib_module_names
                        or root == "__future__"
                        or (sibling and root in TOP_LEVEL)
                    ), (name, mod)


def test_the_layer_check_would_catch_an_upward_import():
    assert _package_imports("from ..numeric import sweep\n", "symbolic") == {"numeric"}
    assert _package_imports("from linetrack_analysis.publish import plots\n", "numeric") == {
        "publish"
    }
    assert _package_imports("from . import geometry\n", "symbolic") == set()


def test_the_symbolic_tier_and_check_run_without_the_heavy_libraries():
    """``linetrack check`` needs sympy and numpy only: casadi, numba, control, scipy are blocked."""
    code = textwrap.dedent(
        """
        import importlib.abc, sys
        BLOCKED = {"casadi", "numba", "control", "scipy", "matplotlib", "skimage", "nbformat"}
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError(f"blocked: {name}")
                return None
        sys.meta_path.insert(0, Block())
        import pkgutil, importlib
        import linetrack_analysis.symbolic as sym, linetrack_analysis.paper as paper
        for pkg in (sym, paper):
            for m in pkgutil.iter_modules(pkg.__path__, pkg.__name__ + "."):
                importlib.import_module(m.name)
        from linetrack_analysis.cli import main
        import contextlib, io
        with contextlib.redirect_stdout(io.StringIO()):
            status = main(["check", "--json"])
        loaded = BLOCKED & {m.split(".")[0] for m in sys.modules}
        print(status, sorted(loaded))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "0 []"


def test_a_blocked_import_is_really_blocked():
    code = (
        "import importlib.abc, sys\n"
        "class B(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] == 'casadi': raise ImportError('blocked')\n"
        "sys.meta_path.insert(0, B())\n"
        "import linetrack_analysis.numeric.casadi_model\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode != 0 and "blocked" in proc.stderr


def test_loading_a_scenario_needs_none_of_the_heavy_libraries(tmp_path):
    """Loading and validating scenarios (the paper's, every packaged one, a mistyped key) and
    refusing a bad file on the command line import neither casadi, python-control, scipy nor
    matplotlib: the time-scale check uses the closed forms of :mod:`.linear_forms`. Every command
    that reads ``--scenario`` refuses the bad file before it imports its numeric stack."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\nff = 1.0\n")
    code = textwrap.dedent(
        f"""
        import importlib.abc, sys
        BLOCKED = {{"casadi", "control", "scipy", "matplotlib", "numba"}}
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError(f"blocked: {{name}}")
                return None
        sys.meta_path.insert(0, Block())
        from importlib import resources
        from linetrack_analysis.numeric.scenario import ScenarioError, load_scenario, paper_scenario
        paper_scenario()
        folder = resources.files("linetrack_analysis").joinpath("scenarios")
        for item in sorted(folder.iterdir(), key=lambda p: p.name):
            if item.name.endswith(".toml") and item.name != "grid.toml":  # the sweep's grid
                with resources.as_file(item) as path:
                    load_scenario(path)
        try:
            load_scenario({str(bad)!r})
        except ScenarioError:
            pass
        else:
            raise SystemExit("the mistyped key was accepted")
        from linetrack_analysis.cli import main
        commands = ["simulate", "sweep", "robustness", "design", "codegen", "direction", "endpoint"]
        statuses = [main(["linearize", "--scenario", {str(bad)!r}])] + [
            main([cmd, "--scenario", {str(bad)!r}, "--out", {str(tmp_path / "o")!r}])
            for cmd in commands
        ]
        loaded = BLOCKED & {{m.split(".")[0] for m in sys.modules}}
        print(statuses, sorted(loaded))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[2, 2, 2, 2, 2, 2, 2, 2] []"


def test_loading_a_grid_or_a_config_needs_none_of_the_heavy_libraries(tmp_path):
    """Grids (the packaged one, a mistyped key) and robustness configs (valid and not) are read
    and validated by :mod:`.numeric.grid` and :mod:`.robustness.config` without sympy, casadi,
    python-control, scipy, matplotlib or numba; on the command line too, before the scenario's
    laws load (a bad file is refused in a fraction of a second)."""
    bad_grid = tmp_path / "bad_grid.toml"
    bad_grid.write_text("[K1]\nvalues = [0.1]\n[limits]\nomega_maxx = 1.0\n")
    bad_config = tmp_path / "bad_config.toml"
    bad_config.write_text("frame_rat = 30.0\n")
    code = textwrap.dedent(
        f"""
        import importlib.abc, sys
        BLOCKED = {{"sympy", "casadi", "control", "scipy", "matplotlib", "numba"}}
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError(f"blocked: {{name}}")
                return None
        sys.meta_path.insert(0, Block())
        from linetrack_analysis.inputs import load_toml
        from linetrack_analysis.numeric.grid import GridError, default_grid, load_grid
        from linetrack_analysis.robustness.config import RobustnessError, config_from_dict
        default_grid()
        refused = 0
        try:
            load_grid({str(bad_grid)!r})
        except GridError:
            refused += 1
        config_from_dict({{"frame_rate": 60, "kappa": [0.1, 10, 5]}})
        try:
            config_from_dict(load_toml({str(bad_config)!r}, "--config"))
        except RobustnessError:
            refused += 1
        from linetrack_analysis.cli import main
        out = {str(tmp_path / "o")!r}
        refused += main(["sweep", "--grid", {str(bad_grid)!r}, "--out", out]) == 2
        refused += main(["robustness", "--config", {str(bad_config)!r}, "--out", out]) == 2
        loaded = BLOCKED & {{m.split(".")[0] for m in sys.modules}}
        print(refused, sorted(loaded))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "4 []"


def test_a_mistyped_key_is_refused_before_sympy_and_the_laws_are_imported(tmp_path):
    """A scenario with a mistyped key outside ``[direction]``/``[endpoint]`` is refused, on the
    command line too, without importing sympy (the laws' declarations, whose parameters are
    those tables' gains): in a fraction of a second."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\nff = 1.0\n")
    code = textwrap.dedent(
        f"""
        import importlib.abc, sys
        BLOCKED = {{"sympy", "casadi", "control", "scipy", "matplotlib", "numba"}}
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError(f"blocked: {{name}}")
                return None
        sys.meta_path.insert(0, Block())
        from linetrack_analysis.numeric.scenario import ScenarioError, load_scenario
        try:
            load_scenario({str(bad)!r})
        except ScenarioError as exc:
            assert "camera.ff" in str(exc), exc
        else:
            raise SystemExit("the mistyped key was accepted")
        from linetrack_analysis.cli import main
        status = main(["simulate", "--scenario", {str(bad)!r}, "--out", {str(tmp_path / "o")!r}])
        loaded = BLOCKED & {{m.split(".")[0] for m in sys.modules}}
        print(status, sorted(loaded))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "2 []"
