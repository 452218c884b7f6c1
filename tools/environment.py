"""Set up the software environment declared in ``environment.toml``.

This module is the project's bootstrap. It uses the standard library only, so
that it runs with the system interpreter before anything is installed::

    python3 tools/environment.py python     # venv + pinned install + kernel
    python3 tools/environment.py debian     # Debian packages for the PDFs
    python3 tools/environment.py bench      # the benchmarks' venv: peers and their compilers
    python3 tools/environment.py lock       # regenerate requirements.lock (and the bench lock)
    python3 tools/environment.py show       # print the parsed declaration

``make test`` and ``make report`` call it; a second call is a no-op (a stamp
file in the virtual environment records the hash of the inputs).

The schema of ``environment.toml`` is documented in ``README.md``. Unknown keys,
wrong types and impossible values are errors (exit status 2) naming the key.
It implements no equation of the paper.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Environment", "EnvironmentError_", "load_environment", "main"]

ROOT = Path(__file__).resolve().parent.parent
STAMP_NAME = ".linetrack-environment-stamp"

# The schema: table -> {key: (type, required)}.
_SCHEMA: dict[str, dict[str, tuple[type, bool]]] = {
    "python": {
        "version": (str, True),
        "venv": (str, True),
        "extras": (list, True),
        "lock": (str, True),
    },
    "jupyter": {"kernel": (str, True), "display_name": (str, True)},
    "debian": {"packages": (list, True)},
    # optional: the benchmarks' own venv (the peers are not runtime dependencies)
    "bench": {
        "venv": (str, True),
        "extras": (list, True),
        "lock": (str, True),
        "debian": (list, True),
    },
}
#: Tables that may be left out.
_OPTIONAL_TABLES = {"bench"}


class EnvironmentError_(ValueError):
    """A malformed ``environment.toml`` (the message names the key and value)."""


@dataclass(frozen=True)
class Bench:
    """The ``[bench]`` table: a separate venv for ``make bench`` with the peers installed.

    Attributes
    ----------
    venv : pathlib.Path
        Absolute path of the benchmarks' venv.
    extras : tuple of str
        Extras installed there (the runtime ones and the peers').
    lock : pathlib.Path
        Its pins, compiled from ``pyproject.toml`` with the main lock as constraints (so every
        package the two share has the same pin).
    debian : tuple of str
        Debian packages the peers need to build (numbalsoda: Fortran and C++ compilers).
    """

    venv: Path
    extras: tuple[str, ...]
    lock: Path
    debian: tuple[str, ...]

    @property
    def python(self) -> Path:
        """The benchmarks' interpreter."""
        return self.venv / "bin" / "python"


@dataclass(frozen=True)
class Environment:
    """The parsed declaration of ``environment.toml``.

    Attributes
    ----------
    python_version : str
        ``major.minor`` of the interpreter the virtual environment is made from.
    venv : pathlib.Path
        Absolute path of the virtual environment.
    extras : tuple of str
        Extras of the package installed into it.
    lock : pathlib.Path
        Absolute path of the pinned requirements (the one place of the pins).
    kernel : str
        Name of the Jupyter kernel registered inside the virtual environment.
    display_name : str
        The kernel's display name.
    debian_packages : tuple of str
        Debian packages the PDF reports need.
    bench : Bench or None
        The benchmarks' own venv, if declared.
    """

    python_version: str
    venv: Path
    extras: tuple[str, ...]
    lock: Path
    kernel: str
    display_name: str
    debian_packages: tuple[str, ...]
    bench: Bench | None = None

    @property
    def python(self) -> Path:
        """The virtual environment's interpreter."""
        return self.venv / "bin" / "python"


def load_environment(path: Path | None = None) -> Environment:
    """Read and validate ``environment.toml``.

    Parameters
    ----------
    path : pathlib.Path, optional
        The file; defaults to the repository's ``environment.toml``.

    Returns
    -------
    Environment
        The validated declaration.

    Raises
    ------
    EnvironmentError_
        On unknown tables or keys, missing keys, wrong types or bad values.
    """
    path = path or ROOT / "environment.toml"
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise EnvironmentError_(f"{path}: cannot read: {exc}") from exc
    schema = data.pop("schema", None)
    if schema != 1:
        raise EnvironmentError_(f"{path.name}: key 'schema' must be 1, got {schema!r}")
    for table in data:
        if table not in _SCHEMA:
            raise EnvironmentError_(f"{path.name}: unknown table [{table}]")
    for table, keys in _SCHEMA.items():
        section = data.get(table)
        if section is None and table in _OPTIONAL_TABLES:
            continue
        if not isinstance(section, dict):
            raise EnvironmentError_(f"{path.name}: missing table [{table}]")
        for key in section:
            if key not in keys:
                raise EnvironmentError_(f"{path.name}: unknown key '{table}.{key}'")
        for key, (typ, required) in keys.items():
            if key not in section:
                if required:
                    raise EnvironmentError_(f"{path.name}: missing key '{table}.{key}'")
                continue
            value = section[key]
            if not isinstance(value, typ):
                raise EnvironmentError_(
                    f"{path.name}: key '{table}.{key}' must be {typ.__name__}, got {value!r}"
                )
            if typ is list and not all(isinstance(v, str) and v for v in value):
                raise EnvironmentError_(
                    f"{path.name}: key '{table}.{key}' must be a list of names, got {value!r}"
                )
    version = data["python"]["version"]
    parts = version.split(".")
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        raise EnvironmentError_(
            f"{path.name}: key 'python.version' must be 'major.minor', got {version!r}"
        )
    bench = None
    if "bench" in data:
        b = data["bench"]
        bench = Bench(
            venv=(ROOT / b["venv"]).resolve(),
            extras=tuple(b["extras"]),
            lock=(ROOT / b["lock"]).resolve(),
            debian=tuple(b["debian"]),
        )
    return Environment(
        bench=bench,
        python_version=version,
        venv=(ROOT / data["python"]["venv"]).resolve(),
        extras=tuple(data["python"]["extras"]),
        lock=(ROOT / data["python"]["lock"]).resolve(),
        kernel=data["jupyter"]["kernel"],
        display_name=data["jupyter"]["display_name"],
        debian_packages=tuple(data["debian"]["packages"]),
    )


def _run(cmd: list[str], **kwargs: object) -> None:
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run(cmd, check=True, **kwargs)  # type: ignore[call-overload]


def _find_interpreter(version: str) -> str:
    """Find a system interpreter of the declared ``major.minor`` version."""
    candidates = [f"python{version}", "python3", sys.executable]
    for name in candidates:
        exe = shutil.which(name) if os.sep not in name else name
        if not exe:
            continue
        out = subprocess.run(
            [exe, "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
            capture_output=True,
            text=True,
            check=False,
        )
        if out.returncode == 0 and out.stdout.strip() == version:
            return exe
    raise EnvironmentError_(
        f"environment.toml: key 'python.version' asks for Python {version}, "
        f"but no python{version} was found on PATH"
    )


def _inputs_hash(env: Environment, lock: Path | None = None) -> str:
    digest = hashlib.sha256()
    for p in (ROOT / "environment.toml", ROOT / "pyproject.toml", lock or env.lock):
        digest.update(p.read_bytes())
    return digest.hexdigest()


def _pinned(env: Environment, name: str) -> str:
    for line in env.lock.read_text(encoding="utf-8").splitlines():
        if line.split(";")[0].strip().startswith(f"{name}=="):
            return line.split(";")[0].strip()
    raise EnvironmentError_(f"{env.lock.name}: no pin for '{name}' (run `make lock`)")


def _install(env: Environment, venv: Path, lock: Path, extras: tuple[str, ...], key: str) -> None:
    """A venv at ``venv`` holding exactly the pins of ``lock`` and the package, editable."""
    python = venv / "bin" / "python"
    if not lock.exists():
        raise EnvironmentError_(f"key '{key}': file {lock} does not exist (run `make lock`)")
    if not python.exists():
        _run([_find_interpreter(env.python_version), "-m", "venv", str(venv)])
    # uv is pinned in the lock like everything else; it installs the rest.
    _run([str(python), "-m", "pip", "install", "--quiet", _pinned(env, "uv")])
    uv = str(venv / "bin" / "uv")
    # byte-compiled once here, as pip would: with PYTHONDONTWRITEBYTECODE set, as on CI
    # machines, every process would otherwise compile the whole stack from source again
    _run([uv, "pip", "sync", "--compile-bytecode", "--python", str(python), str(lock)])
    _run([uv, "pip", "install", "--python", str(python), "--no-deps", "-e", f"{ROOT}[{','.join(extras)}]"])
    _run([str(python), "-m", "compileall", "-q", "-j", "0", str(ROOT / "linetrack_analysis")])


def setup_python(env: Environment) -> None:
    """Create the virtual environment, install the pins and register the kernel."""
    stamp = env.venv / STAMP_NAME
    wanted = _inputs_hash(env)
    if env.python.exists() and stamp.exists() and stamp.read_text().strip() == wanted:
        return
    _install(env, env.venv, env.lock, env.extras, "python.lock")
    _run(
        [
            str(env.python),
            "-m",
            "ipykernel",
            "install",
            "--sys-prefix",
            "--name",
            env.kernel,
            "--display-name",
            env.display_name,
        ]
    )
    stamp.write_text(wanted + "\n")


def setup_bench(env: Environment) -> None:
    """The benchmarks' venv: its Debian compilers, then its pins and the package (``make bench``)."""
    if env.bench is None:
        raise EnvironmentError_("environment.toml: no [bench] table, so no benchmark venv")
    b = env.bench
    setup_debian(env, b.debian, "bench.debian")
    stamp = b.venv / STAMP_NAME
    wanted = _inputs_hash(env, b.lock)
    if b.python.exists() and stamp.exists() and stamp.read_text().strip() == wanted:
        return
    _install(env, b.venv, b.lock, b.extras, "bench.lock")
    stamp.write_text(wanted + "\n")


def missing_debian_packages(env: Environment, packages: tuple[str, ...] | None = None) -> list[str]:
    """The declared Debian packages (or ``packages``) that are not installed."""
    wanted = env.debian_packages if packages is None else packages
    if shutil.which("dpkg-query") is None:
        return list(wanted)
    missing = []
    for pkg in wanted:
        out = subprocess.run(
            ["dpkg-query", "-W", "-f=${Status}", pkg], capture_output=True, text=True, check=False
        )
        if "install ok installed" not in out.stdout:
            missing.append(pkg)
    return missing


def setup_debian(
    env: Environment, packages: tuple[str, ...] | None = None, key: str = "debian.packages"
) -> None:
    """Install the missing Debian packages (as root), or say the exact command."""
    missing = missing_debian_packages(env, packages)
    if not missing:
        return
    command = ["apt-get", "install", "-y", "--no-install-recommends", *missing]
    if os.geteuid() != 0:
        raise EnvironmentError_(
            f"key '{key}': missing " + " ".join(missing) + "; as root run: "
            "apt-get update && " + " ".join(command)
        )
    noninteractive = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    _run(["apt-get", "update", "-q"], env=noninteractive, stdout=subprocess.DEVNULL)
    _run(command, env=noninteractive, stdout=subprocess.DEVNULL)


def lock(env: Environment) -> None:
    """Regenerate ``requirements.lock`` from ``pyproject.toml`` with uv."""
    setup_python(env)
    extras = [arg for extra in env.extras for arg in ("--extra", extra)]
    _run(
        [
            str(env.venv / "bin" / "uv"),
            "pip",
            "compile",
            str(ROOT / "pyproject.toml"),
            *extras,
            "--python-version",
            env.python_version,
            "--universal",
            "--no-header",
            "-o",
            str(env.lock),
        ]
    )
    if env.bench is not None:
        extras = [arg for extra in env.bench.extras for arg in ("--extra", extra)]
        _run(
            [
                str(env.venv / "bin" / "uv"),
                "pip",
                "compile",
                str(ROOT / "pyproject.toml"),
                *extras,
                "--constraint",
                str(env.lock),
                "--python-version",
                env.python_version,
                "--universal",
                "--no-header",
                "-o",
                str(env.bench.lock),
            ]
        )


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring).

    Parameters
    ----------
    argv : list of str, optional
        One action: ``python``, ``debian``, ``bench``, ``lock`` or ``show``.

    Returns
    -------
    int
        0 on success, 1 when a command it runs fails, 2 on a bad
        declaration or usage.
    """
    args = sys.argv[1:] if argv is None else argv
    actions = {"python": setup_python, "debian": setup_debian, "bench": setup_bench, "lock": lock}
    if len(args) != 1 or args[0] not in (*actions, "show"):
        print("usage: environment.py {python|debian|bench|lock|show}", file=sys.stderr)
        return 2
    try:
        env = load_environment()
        if args[0] == "show":
            print(env)
        else:
            actions[args[0]](env)
    except EnvironmentError_ as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except subprocess.CalledProcessError as exc:
        print(f"error: command failed ({exc.returncode}): {' '.join(exc.cmd)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
