"""What produced a committed executed chapter: a stamp in its metadata (no equation).

An executed chapter is committed with its outputs. :func:`stamp_notebook` records, in
``metadata["linetrack"]["stamp"]``, a SHA-256 digest of each thing its outputs depend on:

``package``
    every source file of the installed package (``linetrack_analysis/``: ``.py``, ``.toml``,
    ``.ipynb``, ``.json``, ``.csv``, ``.md``, ``.txt``), by path and content;
``inputs``
    the files the chapters read besides the package (``docs/examples/``) and
    ``environment.toml``;
``pins``
    ``requirements.lock``, the exact versions every run uses;
``cells``
    the chapter's own cells (type and source; not their outputs).

:func:`stale_parts` compares a stored stamp with the current one: a fast test fails when any
chapter is stale, and ``make report`` (:func:`.notebooks.build_reports`) executes only the stale
chapters again, since the same stamp means the same outputs (the chapters are deterministic,
and the digests are of contents, never of times). Nothing here is trusted blindly: a missing
or malformed stamp is stale.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
from pathlib import Path

import nbformat

from ..symbolic.cache import files_digest as _digest
from ..symbolic.cache import source_files

__all__ = [
    "PARTS",
    "SOURCE_SUFFIXES",
    "current_stamp",
    "stale_parts",
    "stamp_notebook",
    "stored_stamp",
]

#: The repository (the package is installed editable from it).
ROOT = Path(__file__).resolve().parents[2]
#: What a stamp records, in order.
PARTS = ("package", "inputs", "pins", "cells")
#: The files of a folder that count as source.
SOURCE_SUFFIXES = frozenset({".py", ".toml", ".ipynb", ".json", ".csv", ".md", ".txt"})
#: The metadata key (``metadata[KEY]["stamp"]``).
KEY = "linetrack"


def _files(folder: Path) -> list[Path]:
    return source_files(folder, SOURCE_SUFFIXES)


@functools.lru_cache(maxsize=8)
def _tree_digests(root: Path) -> tuple[str, str, str]:
    package = _digest(root, _files(root / "linetrack_analysis"))
    inputs = _digest(root, [*_files(root / "docs" / "examples"), root / "environment.toml"])
    pins = _digest(root, [root / "requirements.lock"])
    return package, inputs, pins


def _cells_digest(nb: nbformat.NotebookNode) -> str:
    cells = [[c.cell_type, c.source] for c in nb.cells]
    return hashlib.sha256(json.dumps(cells, ensure_ascii=False).encode()).hexdigest()


def current_stamp(nb: nbformat.NotebookNode, root: Path = ROOT, *, fresh: bool = False) -> dict:
    """The stamp a chapter executed now would carry (no equation).

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The chapter (its cells are read; outputs and metadata are not).
    root : pathlib.Path
        The repository.
    fresh : bool
        Read the files again (by default they are read once per process and root).

    Returns
    -------
    dict
        ``part -> hex digest`` for every part of :data:`PARTS`.
    """
    if fresh:
        _tree_digests.cache_clear()
    package, inputs, pins = _tree_digests(Path(root).resolve())
    return {"package": package, "inputs": inputs, "pins": pins, "cells": _cells_digest(nb)}


def stored_stamp(nb: nbformat.NotebookNode) -> dict | None:
    """The stamp a chapter carries, or None when it has none (no equation).

    Parameters
    ----------
    nb : nbformat.NotebookNode
        A stored chapter.

    Returns
    -------
    dict or None
        ``part -> hex digest``.
    """
    stamp = nb.metadata.get(KEY, {}).get("stamp")
    return dict(stamp) if isinstance(stamp, dict) else None


def stamp_notebook(
    nb: nbformat.NotebookNode, stamp: dict | None = None, root: Path = ROOT
) -> nbformat.NotebookNode:
    """A copy of an executed chapter carrying its stamp (no equation).

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The executed chapter.
    stamp : dict, optional
        The stamp taken before it was executed (:func:`current_stamp`); by default taken now.
    root : pathlib.Path
        The repository.

    Returns
    -------
    nbformat.NotebookNode
        The copy, ``metadata["linetrack"]["stamp"]`` set.
    """
    nb = copy.deepcopy(nb)
    nb.metadata.setdefault(KEY, {})["stamp"] = dict(stamp or current_stamp(nb, root))
    return nb


def stale_parts(nb: nbformat.NotebookNode, root: Path = ROOT, *, fresh: bool = False) -> list[str]:
    """What changed since a stored chapter was executed (no equation).

    Parameters
    ----------
    nb : nbformat.NotebookNode
        A stored chapter.
    root : pathlib.Path
        The repository.
    fresh : bool
        Read the files again (see :func:`current_stamp`).

    Returns
    -------
    list of str
        The parts of :data:`PARTS` whose digest differs, ``["stamp"]`` when the chapter has no
        stamp or a malformed one; empty when the stored outputs are current.
    """
    stored = stored_stamp(nb)
    if stored is None or set(stored) != set(PARTS):
        return ["stamp"]
    now = current_stamp(nb, root, fresh=fresh)
    return [part for part in PARTS if stored[part] != now[part]]
