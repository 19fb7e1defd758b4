"""Output files and folders that a crash never leaves half-written, and
that never destroy anything a user did not ask us to replace.

The rules, checked with `lstat` (a symbolic link is never followed):

- An existing output folder must be a real folder, an existing output
  file a regular file; anything else (a symbolic link, a device, a FIFO, a
  socket) is refused, `overwrite` or not.
- `overwrite` replaces only an empty folder or one this project wrote:
  every output folder gets a marker file (`MARKER`) when it is written.
- Nothing that is an input of the run, or holds one, is replaced.
- The results are written into a temporary folder beside the output and
  moved into place when the run succeeds. An exception (Ctrl+C and SIGTERM
  included: see `errors.Terminated`) removes it. Only a SIGKILL can leave
  one behind; the next run into the same place removes it.
"""

import contextlib
import json
import os
import secrets
import shutil
import signal
import socket
import stat
import tempfile
from pathlib import Path

from drake_imitation.errors import ImitationError

# Written into every output folder: what `overwrite` may replace.
MARKER = ".drake-imitation-output"
# Temporary folders are named ".<output name><TEMPORARY>.<random>".
TEMPORARY = ".drake-imitation-tmp"


@contextlib.contextmanager
def atomic_path(path):
    """Yields a temporary path beside `path`; renames it onto `path` only if
    the block finishes without an exception.

    Args:
        path: The final file name.

    Yields:
        A `Path` in the same directory to write to. Its suffix equals the
        final one, so libraries that append suffixes (numpy's `.npz`) keep it.

    Raises:
        OSError: naming `path` when the write fails without naming a file
            (a full disk).
    """
    path = Path(path)
    with named_os_errors(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix
        )
        os.close(fd)
    tmp = Path(tmp)
    try:
        with named_os_errors(path):
            os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes it 0600
            yield tmp
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def named_os_errors(path):
    """Gives an `OSError` raised in the block that names no file `path`'s
    name (writing to an open file on a full disk names none)."""
    try:
        yield
    except OSError as e:
        if e.filename is not None or e.errno is None:
            raise
        raise OSError(e.errno, e.strerror, str(path)) from e


def write_text_atomic(path, text):
    """Writes `text` to `path` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def current_umask():
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _lstat(path):
    try:
        return os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None  # a file above it is reported by _check_parents
    except OSError as e:
        raise ImitationError(f"{path}: {e.strerror}") from None


def _kind(mode):
    """What a non-folder, non-regular file is, for messages."""
    for test, name in (
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISREG, "a file"),
        (stat.S_ISDIR, "a folder"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def _check_parents(path, what):
    """The first existing folder above `path` must be a folder."""
    for parent in Path(os.path.abspath(path)).parents:
        if parent.exists():
            if not parent.is_dir():
                raise ImitationError(f"{what} {path}: {parent} is not a folder")
            return


def _inputs_inside(folder, inputs):
    """The inputs that are `folder` or lie inside it (followed or not)."""
    where = Path(folder).resolve()
    found = []
    for path in inputs:
        for candidate in (Path(os.path.abspath(path)), Path(path).resolve()):
            if candidate == where or candidate.is_relative_to(where):
                found.append(path)
                break
    return found


def check_output_file(path, overwrite=False, inputs=()):
    """Refuses an output file that could not be written without loss.

    An existing `path` must be a regular file (not a symbolic link, a
    folder or a device), is replaced only with `overwrite`, and never when
    it is one of `inputs`.

    Raises:
        ImitationError: naming the file.
    """
    path = Path(path)
    st = _lstat(path)
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise ImitationError(
                f"{path} exists and is {_kind(st.st_mode)}, not a regular "
                f"file; choose another name"
            )
        if not overwrite:
            raise ImitationError(
                f"{path} exists; choose another name or pass --overwrite"
            )
        for source in inputs:
            with contextlib.suppress(OSError):
                if os.path.samefile(source, path):
                    raise ImitationError(
                        f"{path} is the input {source}; writing the output "
                        f"there would destroy it, choose another name"
                    )
    _check_parents(path, "output file")


def check_real_folder(path, what="output folder"):
    """Refuses a `path` that exists and is not a real folder (a file, a
    symbolic link, a device) or that lies under a file.

    Returns:
        Its `os.lstat` result, or None if it does not exist.

    Raises:
        ImitationError: naming the path.
    """
    st = _lstat(path)
    if st is not None and not stat.S_ISDIR(st.st_mode):
        raise ImitationError(
            f"{what} {path} exists and is {_kind(st.st_mode)}; choose "
            f"another --out"
        )
    _check_parents(path, what)
    return st


def check_output_folder(out_dir, overwrite=False, inputs=()):
    """Refuses, before anything is loaded or run, an output folder that
    could not be written without loss.

    Refused: an `out_dir` that exists and is not a real folder (a file, a
    symbolic link, a device); a non-empty one without `overwrite`, or with
    `overwrite` when this project did not write it (it has no `MARKER`);
    one that lies under a file; the current folder or one that holds it;
    one that holds any of `inputs` (replacing it would delete what the run
    reads).

    Raises:
        ImitationError: naming the folder.
    """
    out_dir = Path(os.path.abspath(out_dir))  # "a/b/.." is "a"
    st = check_real_folder(out_dir)
    if st is not None:
        try:
            entries = os.listdir(out_dir)
        except OSError as e:
            raise ImitationError(
                f"output folder {out_dir}: {e.strerror}"
            ) from None
        if entries and not overwrite:
            raise ImitationError(
                f"output folder {out_dir} exists and is not empty; choose "
                f"another --out or pass --overwrite"
            )
        if entries and MARKER not in entries:
            raise ImitationError(
                f"output folder {out_dir} is not empty and was not written "
                f"by drake-imitation (it has no {MARKER}); --overwrite "
                f"replaces only an empty folder or an earlier output"
            )
        found = _unremovable(out_dir) if entries else None
        if found is not None:
            raise ImitationError(
                f"output folder {out_dir} holds {found[0]}, which is "
                f"{_kind(found[1])}; it is not replaced"
            )
    if Path.cwd().resolve().is_relative_to(out_dir.resolve()):
        raise ImitationError(
            f"output folder {out_dir} is the current folder or holds it; "
            f"choose another --out"
        )
    found = _inputs_inside(out_dir, inputs)
    if found:
        raise ImitationError(
            f"output folder {out_dir} holds the input {found[0]}, which "
            f"replacing the folder would delete; choose another --out"
        )


def _write_marker(folder):
    (folder / MARKER).write_text(
        json.dumps(
            {
                "written_by": "drake-imitation",
                "pid": os.getpid(),
                "host": socket.gethostname(),
            }
        )
        + "\n"
    )


def _owner_is_gone(folder):
    """Whether `folder` is a temporary folder of ours whose process ended
    (it died by SIGKILL: every other end removes its own)."""
    try:
        owner = json.loads((folder / MARKER).read_text())
        pid, host = int(owner["pid"]), owner["host"]
    except (OSError, ValueError, KeyError, TypeError):
        return False
    if host != socket.gethostname():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def _remove_stale_temporaries(out_dir):
    """Removes what killed runs into `out_dir` left beside it."""
    prefix = f".{out_dir.name}{TEMPORARY}."
    with contextlib.suppress(OSError):
        for entry in out_dir.parent.iterdir():
            if not entry.name.startswith(prefix):
                continue
            st = _lstat(entry)
            if (
                st is not None
                and stat.S_ISDIR(st.st_mode)
                and (_owner_is_gone(entry))
            ):
                _remove_tree(entry)


def _unremovable(folder):
    """The first entry under `folder` that is not a folder, a regular file
    or a symbolic link (a device, a FIFO, a socket), or None."""
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = os.path.join(root, name)
            mode = os.lstat(path).st_mode
            if not (
                stat.S_ISDIR(mode) or stat.S_ISREG(mode) or stat.S_ISLNK(mode)
            ):
                return path, mode
    return None


def _remove_tree(folder):
    """Removes a folder this project wrote, unless it holds anything but
    folders, regular files and symbolic links (links are removed, never
    followed)."""
    found = _unremovable(folder)
    if found is not None:
        raise ImitationError(
            f"{found[0]} is {_kind(found[1])}; {folder} is not removed"
        )
    # The marker goes last: a removal cut short leaves a folder that is
    # still recognisably ours, which the next run removes.
    for entry in Path(folder).iterdir():
        if entry.name == MARKER:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()
    (Path(folder) / MARKER).unlink(missing_ok=True)
    Path(folder).rmdir()


@contextlib.contextmanager
def _signals_deferred():
    """SIGINT and SIGTERM wait until the block is done (main thread only;
    elsewhere the block runs as it is)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    signals = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, signals)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextlib.contextmanager
def output_folder(out_dir, overwrite=False, inputs=()):
    """A temporary folder that becomes `out_dir` only if the block succeeds.

    Args:
        out_dir: The final folder.
        overwrite: Replace an existing non-empty `out_dir` that an earlier
            run wrote.
        inputs: Files the run reads; `out_dir` must not hold any.

    Raises:
        ImitationError: as `check_output_folder` (checked before the block
            runs and again before the old folder is replaced), or if the
            folder cannot be created (naming it, not the temporary one).
    """
    out_dir = Path(os.path.abspath(out_dir))  # "a/b/.." is "a"
    check_output_folder(out_dir, overwrite, inputs)
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale_temporaries(out_dir)
        work = Path(
            tempfile.mkdtemp(
                prefix=f".{out_dir.name}{TEMPORARY}.", dir=out_dir.parent
            )
        )
    except OSError as e:
        raise ImitationError(
            f"cannot create output folder {out_dir}: {e.strerror or e}"
        ) from None
    try:
        with named_os_errors(out_dir):
            os.chmod(work, 0o777 & ~current_umask())  # mkdtemp makes 0700
            _write_marker(work)
            yield work
            check_output_folder(out_dir, overwrite, inputs)
            # The swap and the old folder's removal are not interrupted: a
            # signal then takes effect once the new results are in place.
            with _signals_deferred():
                old = None
                if _lstat(out_dir) is not None:
                    old = out_dir.parent / (
                        f".{out_dir.name}{TEMPORARY}.old.{secrets.token_hex(4)}"
                    )
                    out_dir.rename(old)
                try:
                    work.rename(out_dir)
                except OSError:
                    if old is not None:
                        old.rename(out_dir)  # the earlier output stays
                    raise
                if old is not None:
                    _remove_tree(old)
    finally:
        if work.exists():
            _remove_tree(work)
