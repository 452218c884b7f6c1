"""The paper's sweep and robustness study, computed once per ``make report`` and shared.

``linetrack report`` (:func:`.pipeline.build_report`) runs the default sweep and
the robustness study once, writes them to ``reports/``, and stores the results
for the chapters it then executes (:func:`handed_over`: the folder named by
:data:`ENV`, a private temporary folder of that run). A chapter asks :func:`paper_sweep` or :func:`paper_robustness`: in a
report run it gets the stored result, anywhere else (JupyterLab) it computes it.

It implements no equation of the paper.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = [
    "ENV",
    "direction_scenario",
    "direction_study",
    "endpoint_scenario",
    "endpoint_study",
    "handed_over",
    "paper_robustness",
    "paper_sweep",
    "store",
]

#: The environment variable naming the folder of stored results (set by ``linetrack report``).
ENV = "LINETRACK_RESULTS"


def _stored(name: str) -> Any | None:
    folder = os.environ.get(ENV)
    path = Path(folder) / f"{name}.pickle" if folder else None
    if path is None or not path.is_file():
        return None
    with path.open("rb") as fh:  # written by this toolkit's own report run, never by a user
        return pickle.load(fh)


def _packaged(name: str):
    """A scenario file shipped in ``linetrack_analysis/scenarios/``, loaded and validated."""
    from importlib import resources

    from ..numeric.scenario import load_scenario

    packaged = resources.files("linetrack_analysis").joinpath(f"scenarios/{name}")
    with resources.as_file(packaged) as path:
        return load_scenario(path)


def store(
    folder: Path,
    *,
    sweep: Any = None,
    robustness: Any = None,
    direction: Any = None,
    endpoint: Any = None,
) -> None:
    """Store results for the chapters of one report run (no equation).

    Parameters
    ----------
    folder : pathlib.Path
        The run's private folder (then set :data:`ENV` to it).
    sweep : SweepResult, optional
        The default sweep.
    robustness : RobustnessReport, optional
        The robustness studies.
    direction : DirectionStudy, optional
        The directed-line study of the packaged ``direction.toml``.
    endpoint : EndpointStudy, optional
        The end-point study of the packaged ``endpoint.toml``.
    """
    for name, value in (
        ("sweep", sweep),
        ("robustness", robustness),
        ("direction", direction),
        ("endpoint", endpoint),
    ):
        if value is not None:
            with (folder / f"{name}.pickle").open("wb") as fh:
                pickle.dump(value, fh)


@contextlib.contextmanager
def handed_over(
    *,
    sweep: Any = None,
    robustness: Any = None,
    direction: Any = None,
    endpoint: Any = None,
) -> Iterator[Path]:
    """Stored results (:func:`store`), with :data:`ENV` naming them, while the block runs (no equation).

    The folder is a private temporary one, removed afterwards; :data:`ENV` gets its previous
    value back (or none), however the block ends.

    Parameters
    ----------
    sweep : SweepResult, optional
        The default sweep.
    robustness : RobustnessReport, optional
        The robustness studies.
    direction : DirectionStudy, optional
        The directed-line study of the packaged ``direction.toml``.
    endpoint : EndpointStudy, optional
        The end-point study of the packaged ``endpoint.toml``.

    Yields
    ------
    pathlib.Path
        The folder.
    """
    with tempfile.TemporaryDirectory(prefix="linetrack-results-") as stored:
        store(
            Path(stored), sweep=sweep, robustness=robustness, direction=direction, endpoint=endpoint
        )
        previous = os.environ.get(ENV)
        os.environ[ENV] = stored
        try:
            yield Path(stored)
        finally:
            if previous is None:
                os.environ.pop(ENV, None)
            else:
                os.environ[ENV] = previous


def paper_sweep():
    """The default grid swept on the paper's scenario (Eqs. 11 + 14 over the gains).

    Returns
    -------
    SweepResult
        The stored result of the report run, or a fresh one.
    """
    from ..numeric import sweep
    from ..numeric.scenario import paper_scenario

    return _stored("sweep") or sweep.run_sweep(sweep.default_grid(), paper_scenario())


def paper_robustness():
    """Every robustness study of the paper's scenario with the default settings (Eqs. 6, 10-16 perturbed).

    Returns
    -------
    RobustnessReport
        The stored result of the report run, or a fresh one.
    """
    from ..numeric.scenario import paper_scenario
    from ..robustness import RobustnessConfig, run_all

    return _stored("robustness") or run_all(paper_scenario(), RobustnessConfig())


def direction_scenario():
    """The packaged ``scenarios/direction.toml``: the paper's robot between two limits (Eq. 10).

    Returns
    -------
    Scenario
        The default scenario of ``linetrack direction``.
    """
    return _packaged("direction.toml")


def direction_study():
    """The directed-line study of the packaged scenario (Section VII; Eqs. 1, 3, 5, 10, 14).

    Returns
    -------
    DirectionStudy
        The stored result of the report run, or a fresh one.
    """
    from ..direction.study import run_direction

    return _stored("direction") or run_direction(direction_scenario())


def endpoint_scenario():
    """The packaged ``scenarios/endpoint.toml``: a webcam robot parking on the line's end (Eqs. 1, 10).

    Returns
    -------
    Scenario
        The default scenario of ``linetrack endpoint``.
    """
    return _packaged("endpoint.toml")


def endpoint_study():
    """The end-point study of the packaged scenario (Section VII; Eqs. 1, 10).

    Returns
    -------
    EndpointStudy
        The stored result of the report run, or a fresh one.
    """
    from ..endpoint.study import run_endpoint

    return _stored("endpoint") or run_endpoint(endpoint_scenario())
