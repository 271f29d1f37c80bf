"""Safe output files: never overwrite without ``force``, clear errors, nothing half-written.

Every file slipmj writes (logs, videos, tables, plots) goes through :func:`atomic_output`: the
data goes to a temporary file beside the target, which is renamed onto the target only when
writing succeeded, so a failed or interrupted run never leaves a truncated file under the name
the user asked for. MCAP logs are the one exception by design: their temporary file is named
``NAME.partial`` and is kept when the run fails, because a partial log is still readable
(``slipmj inspect NAME.partial``) and is what one wants after a crash.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from slipmj.params import ParameterError

PARTIAL_SUFFIX = ".partial"


class OutputError(ParameterError):
    """An output path that cannot be used: it exists (and no force), or its folder is unusable.

    A ParameterError, so the command line reports it as invalid input (exit code 2).
    """


def _check_folder(folder: Path, what: str) -> None:
    if not folder.exists():
        raise OutputError(f"the folder {str(folder)!r} for {what} does not exist; create it "
                          f"first or choose another path")
    if not folder.is_dir():
        raise OutputError(f"{str(folder)!r} (the folder for {what}) is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"the folder {str(folder)!r} for {what} is not writable")


def check_output_path(path: str | os.PathLike, *, force: bool = False) -> Path:
    """Validate an output file path and return it as a Path.

    Raises OutputError if its folder is missing, not a folder or not writable, if the path is a
    folder, or if the file exists and ``force`` is false.
    """
    path = Path(path)
    _check_folder(path.parent if str(path.parent) else Path("."), str(path))
    if path.is_dir():
        raise OutputError(f"{str(path)!r} is a folder; give a file name")
    if path.exists() and not force:
        raise OutputError(f"{str(path)!r} exists; pass --force to overwrite it")
    return path


def prepare_output_dir(path: str | os.PathLike) -> Path:
    """Make sure ``path`` is a writable folder, creating it if its parent exists."""
    path = Path(path)
    if path.exists():
        _check_folder(path, "the outputs")
        return path
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"cannot create the output folder {str(path)!r}: its parent "
                          f"{str(parent)!r} does not exist")
    try:
        path.mkdir()
    except OSError as err:
        raise OutputError(f"cannot create the output folder {str(path)!r}: "
                          f"{err.strerror}") from None
    return path


def partial_path(path: str | os.PathLike) -> Path:
    """Where a log is written while its run goes on: ``NAME.partial`` beside ``NAME``."""
    path = Path(path)
    return path.with_name(path.name + PARTIAL_SUFFIX)


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, *, force: bool = False,
                  keep_partial: bool = False) -> Iterator[Path]:
    """Yield a temporary path to write; on success rename it onto ``path``.

    keep_partial=False: the temporary file is hidden (``.NAME.tmp-PID``) and deleted if the
    block raises. keep_partial=True: it is ``NAME.partial`` and kept if the block raises (for
    logs, whose prefix stays readable). The target is checked with :func:`check_output_path`
    both before and after writing (something else may have created it meanwhile).
    """
    target = check_output_path(path, force=force)
    if keep_partial:
        tmp = partial_path(target)
    else:
        tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        tmp.unlink(missing_ok=True)
        tmp.touch()  # the real writability test (os.access says yes to root on a read-only disk)
    except OSError as err:
        raise OutputError(f"cannot write {str(target)!r}: {err.strerror}") from None
    try:
        yield tmp
        check_output_path(target, force=force)
        os.replace(tmp, target)
    except BaseException:
        if not keep_partial:
            tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | os.PathLike, text: str, *, force: bool = False) -> Path:
    """Write a text file atomically (see :func:`atomic_output`); returns the path."""
    with atomic_output(path, force=force) as tmp:
        tmp.write_text(text)
    return Path(path)
