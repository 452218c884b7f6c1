"""Writing outputs atomically: a failed or interrupted run leaves the old ones in place.

:func:`atomic_write_bytes` replaces one file; :func:`write_output_set`
replaces a command's whole set of files at once: everything is written into a
staging folder first, and only then moved into place, with Ctrl-C held back
during the moves, so that the folder holds either the complete old set or the
complete new one. :func:`check_writable` tells, before any computation,
whether an output folder can be written at all.

It implements no equation of the paper (standard library only).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_bytes", "check_writable", "write_output_set"]


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    Parameters
    ----------
    path : pathlib.Path
        The destination; its folder must exist.
    data : bytes
        The content.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line endings) to ``path`` atomically.

    Parameters
    ----------
    path : pathlib.Path
        The destination; its folder must exist.
    text : str
        The content.
    """
    atomic_write_bytes(path, text.encode("utf-8"))


def check_writable(out: Path) -> str | None:
    """Why files cannot be written into the folder ``out`` (created if missing), or None (no equation).

    Parameters
    ----------
    out : pathlib.Path
        The output folder; it need not exist yet.

    Returns
    -------
    str or None
        The reason (a file where a folder is needed, no permission, a
        read-only file system), or None when a file can be created there.
        Nothing is left behind either way.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        return "exists and is not a folder"
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        return f"{str(probe)!r} is a file, not a folder"
    try:
        fd, tmp = tempfile.mkstemp(dir=probe, prefix=".linetrack-probe-")
    except OSError as exc:
        return f"cannot write into {str(probe)!r} ({exc.strerror or exc})"
    os.close(fd)
    os.unlink(tmp)
    return None


@contextlib.contextmanager
def _interrupts_held() -> Iterator[None]:
    """Hold SIGINT back inside the block; deliver it (KeyboardInterrupt) after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def write_output_set(
    out: Path, writers: Sequence[tuple[str, Callable[[Path], None]]]
) -> list[Path]:
    """Write a set of files into ``out`` all at once, or not at all (no equation).

    Parameters
    ----------
    out : pathlib.Path
        The output folder (created if missing). Files of other names in it
        are left alone.
    writers : sequence of (str, callable)
        ``(file name, write(path))``: each writes its file at the path given.

    Returns
    -------
    list of pathlib.Path
        The files now in ``out``, in the order given.

    Raises
    ------
    BaseException
        Whatever a writer raised (KeyboardInterrupt included): the staged
        files are removed and ``out`` keeps its previous files.
    """
    out = Path(out)
    created = [p for p in (out, *out.parents) if not p.exists()]
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out, prefix=".staging-"))
    done = False
    try:
        for name, write in writers:
            write(stage / name)
        with _interrupts_held():
            for name, _ in writers:
                os.replace(stage / name, out / name)
        done = True
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        if not done:  # leave no empty folder behind that this call created
            for folder in created:
                with contextlib.suppress(OSError):
                    folder.rmdir()
    return [out / name for name, _ in writers]
