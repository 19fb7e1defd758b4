"""Writing output files and folders so that a crash never leaves a
half-written one, and results or inputs are never replaced by accident."""

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

from drake_imitation.errors import ImitationError


@contextlib.contextmanager
def atomic_path(path):
    """Yields a temporary path beside `path`; renames it onto `path` only if
    the block finishes without an exception.

    Args:
        path: The final file name.

    Yields:
        A `Path` in the same directory to write to. Its suffix equals the
        final one, so libraries that append suffixes (numpy's `.npz`) keep it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix
    )
    os.close(fd)
    tmp = Path(tmp)
    os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes it 0600
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path, text):
    """Writes `text` to `path` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def current_umask():
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_file(path, overwrite=False):
    """Refuses to replace an existing file unless `overwrite`.

    Raises:
        ImitationError: naming the file.
    """
    path = Path(path)
    if path.is_dir():
        raise ImitationError(f"{path} is a folder, not a file")
    if path.exists() and not overwrite:
        raise ImitationError(
            f"{path} exists; choose another name or pass --overwrite")


def check_output_folder(out_dir, overwrite=False, inputs=()):
    """Refuses, before anything is loaded or run, an output folder that
    exists and is not empty (unless `overwrite`), that is a file or lies
    under one, that is the current folder or holds it, or that holds one
    of `inputs` (replacing it would delete what the run reads).

    Raises:
        ImitationError: naming the folder.
    """
    out_dir = Path(out_dir)
    if out_dir.is_file() and not overwrite:
        raise ImitationError(
            f"output folder {out_dir} exists and is a file; choose another "
            f"--out or pass --overwrite")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not overwrite:
        raise ImitationError(
            f"output folder {out_dir} exists and is not empty; choose "
            f"another --out or pass --overwrite")
    for parent in out_dir.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise ImitationError(
                    f"output folder {out_dir}: {parent} is a file")
            break
    where = out_dir.resolve()
    if Path.cwd().resolve().is_relative_to(where):
        raise ImitationError(
            f"output folder {out_dir} is the current folder or holds it; "
            f"choose another --out")
    for path in inputs:
        if Path(path).resolve().is_relative_to(where):
            raise ImitationError(
                f"output folder {out_dir} holds the input {path}, which "
                f"replacing the folder would delete; choose another --out")


@contextlib.contextmanager
def output_folder(out_dir, overwrite=False):
    """A temporary folder that becomes `out_dir` only if the block succeeds.

    Args:
        out_dir: The final folder.
        overwrite: Replace an existing non-empty `out_dir`.

    Raises:
        ImitationError: as `check_output_folder`, or if the folder cannot
            be created (naming it, not the temporary one).
    """
    check_output_folder(out_dir, overwrite)
    out_dir = Path(out_dir).absolute()
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.",
                                     dir=out_dir.parent))
    except OSError as e:
        raise ImitationError(
            f"cannot create output folder {out_dir}: {e.strerror or e}"
        ) from None
    os.chmod(work, 0o777 & ~current_umask())  # mkdtemp makes it 0700
    try:
        yield work
        if out_dir.is_dir():
            shutil.rmtree(out_dir)
        elif out_dir.exists():
            out_dir.unlink()
        work.rename(out_dir)
    finally:
        if work.exists():
            shutil.rmtree(work)
